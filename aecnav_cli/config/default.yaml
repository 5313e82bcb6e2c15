# The built-in default of `aecnav find`: a copy of configs/default.yaml shipped in the package (a test keeps
# the two equal).
# The embedded default: a procedural house world rendered on the CPU, ground-truth ("oracle")
# perception with a realistic noise model, and the paper's parameters. Runs on a fresh laptop.
sim:
  type: procedural
encoder:
  type: oracle
detector:
  type: oracle
nav: {}        # every field defaults to the paper's value (docs/method.md); `aecnav config show --explain` lists them
run:
  episodes: 100
  seed: 0
