# Scoring only the frontiers nearest by path (nav.explore.max_candidates; 0 = every frontier, the
# paper's Eq. 8 and the default) against scoring all of them. Run at the paper's 640x480 with
#   aecnav ablate --config configs/default.yaml --grid configs/ablations/candidates.yaml --episodes 100
base: AECNav (full)
bootstrap_samples: 2000
variants:
  - {name: 24 nearest frontiers, group: candidate cap, set: {nav.explore.max_candidates: 24}}
  - {name: 12 nearest frontiers, group: candidate cap, set: {nav.explore.max_candidates: 12}}
  - {name: 6 nearest frontiers, group: candidate cap, set: {nav.explore.max_candidates: 6}}
