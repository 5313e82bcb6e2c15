# How many frontiers Eq. 8 scores: the default, the 12 nearest by path (nav.explore.max_candidates:
# 12), against every frontier (0, the paper), the 24 nearest (the default before 2026-12-22) and a
# tighter cap. Run at the paper's 640x480 with
#   aecnav ablate --config configs/default.yaml --grid configs/ablations/candidates.yaml --episodes 100
# and on the bigger houses with --config configs/sets/hm3d-sized.yaml.
base: AECNav (full)
bootstrap_samples: 2000
variants:
  - {name: every frontier (the paper's Eq. 8), group: candidate cap, set: {nav.explore.max_candidates: 0}}
  - {name: 24 nearest frontiers, group: candidate cap, set: {nav.explore.max_candidates: 24}}
  - {name: 6 nearest frontiers, group: candidate cap, set: {nav.explore.max_candidates: 6}}
