#pragma once
// The --model options of calibrate, diagnose, synth and run (model/model_spec.hpp):
//   --model analytic:FILE     FILE = {"parameters": {key: value}, "free": [{"name", "unit", "lower", "upper", "log_scale"}]}
//   --model dem:CONFIG        (or just CONFIG.ini) the DEM replay of the scenario config; `--section.key VALUE`
//                             overrides on the command line apply to every replay
//   --model liggghts:CONFIG_OR_DECK  the same runs in LIGGGHTS (an exported deck per run, --liggghts-ranks N)
//   --free KEY:LOWER:UPPER[:log]   free parameters (repeatable; default: the model's own default set)
#include <boost/program_options.hpp>

#include "rstdem/pipeline/model/model_spec.hpp"

namespace rstdem::pipeline::cli {

void add_model_options(boost::program_options::options_description& opts, ModelArgs& a);

}  // namespace rstdem::pipeline::cli
