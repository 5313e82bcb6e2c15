# Exploring with the semantic prior S against exploring without it (and the paper's literal S), on
# the same episodes with house-clustered intervals: the comparison the reference tables report at
# 640x480. Run with
#   aecnav ablate --config configs/default.yaml --grid configs/ablations/semantic.yaml --episodes 100
base: AECNav (full)
bootstrap_samples: 2000
variants:
  - {name: w/o semantic prior, group: exploration, set: {nav.explore.use_semantic: false}}
