# Benchmarks are run through the CLI (`rstdem bench ...`) and the scripts in this folder; see bench/README.md.
