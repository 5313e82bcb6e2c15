# configs/ablations/baselines.yaml with a detector that makes no false positives (detector.fp_rate=0)
# in every row, the base included (pass --set detector.fp_rate=0): how much of the baselines' gap is
# the oracle's per-frame false positives. Run with
#   aecnav ablate --config configs/default.yaml --grid configs/ablations/baselines-nofp.yaml --set detector.fp_rate=0 --episodes 100
base: AECNav (full)
bootstrap_samples: 2000
variants:
  - {name: "VLFM-style (value map only, first detection)", group: baselines, config: ../baselines/vlfm.yaml, set: {detector.fp_rate: 0.0}}
  - {name: nearest frontier (CoW-style), group: baselines, config: ../baselines/nearest-frontier.yaml, set: {detector.fp_rate: 0.0}}
  - {name: ApexNav-style average fusion, group: baselines, config: ../baselines/apexnav-fusion.yaml, set: {detector.fp_rate: 0.0}}
  - {name: w/o semantic prior, group: exploration, set: {nav.explore.use_semantic: false}}
