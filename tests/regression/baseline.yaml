# Regression baseline of the case matrix (tests/regression, docs/sweeps.md).
# Written by `dvio matrix --write-baseline`: regenerate it with scripts/regenerate-baseline.sh
# rather than editing the numbers.  A case regresses when it used to succeed and now fails, or
# when its xy_rmse (the paper's RMSE(X-Y) = (RMSE X + RMSE Y) / 2, m) exceeds the value here by
# more than `tolerance` (a fraction).  `cases: all` runs every configs/caseNN.yaml.
tolerance: 0.25
scenarios:
  features:
    seeds: "1"
    duration: 180
    camera: features
    cases: all
    timeout: 150
    expect: {}
  render:
    seeds: "1"
    duration: 40
    camera: render
    cases: [case01]
    timeout: 170
    expect: {}
