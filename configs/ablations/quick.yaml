# A quick look (CI time): the three components of Table IV against the full method. Run with
#   aecnav ablate --config configs/default.yaml --grid configs/ablations/quick.yaml --episodes 4
base: AECNav (full)
bootstrap_samples: 1000
variants:
  - name: no gate
    group: Table III
    set: {nav.gate.enabled: false}
  - name: w/o consolidation
    group: Table IV
    set: {nav.evidence.fusion: none}
  - name: w/o active acquisition
    group: Table IV
    set: {nav.explore.lambda_info: 0.0, nav.explore.lambda_dist: 0.0}
