# ApexNav-style target fusion (Zhang et al., 2025): detections of a cluster are fused by averaging
# their goal scores (commit once the mean exceeds nav.evidence.average_threshold) instead of the
# log-odds belief with confuser and miss evidence. Everything else is AECNav's default loop, so
# this row isolates the fusion rule.
sim:
  type: procedural
encoder:
  type: oracle
detector:
  type: oracle
nav:
  evidence:
    fusion: average
run:
  episodes: 100
  seed: 0
