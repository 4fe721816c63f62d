#include "rstdem/pipeline/commands.hpp"

namespace rstdem::pipeline {

// One declaration and one table row per subcommand (implemented in cmd_<name>.cpp).
// Add new subcommands here; keep the names exactly as documented in README.md.

const std::vector<Command>& commands() {
  static const std::vector<Command> table = {
  };
  return table;
}

}  // namespace rstdem::pipeline
