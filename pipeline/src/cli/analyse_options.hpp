#pragma once
// `rstdem analyse`'s options, also read from a run config's analyse_args (cmd_run.cpp).
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "rstdem/pipeline/measured/analyse.hpp"

namespace rstdem::pipeline::cli {

/// Missing inputs or --out: the usage and what is missing (the command exits with 2, as for other usage errors).
struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// The options after the command name; nullopt after --help (printed). UsageError for missing inputs or --out,
/// std::invalid_argument for a bad value.
std::optional<AnalyseStageOptions> parse_analyse(const std::vector<std::string>& args);

}  // namespace rstdem::pipeline::cli
