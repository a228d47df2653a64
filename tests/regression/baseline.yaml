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
    expect:
      case01: { status: ok, xy_rmse: 0.069722, planar_rmse: 0.099060 }
      case02: { status: ok, xy_rmse: 0.069956, planar_rmse: 0.099421 }
      case03: { status: ok, xy_rmse: 0.247144, planar_rmse: 0.359760 }
      case04: { status: ok, xy_rmse: 0.247827, planar_rmse: 0.360531 }
      case05: { status: ok, xy_rmse: 0.108319, planar_rmse: 0.167190 }
      case06: { status: ok, xy_rmse: 0.223266, planar_rmse: 0.316626 }
      case07: { status: failed }
      case08: { status: failed }
      case09: { status: failed }
      case10: { status: failed }
  render:
    seeds: "1"
    duration: 40
    camera: render
    cases: [case01]
    timeout: 170
    expect:
      case01: { status: ok, xy_rmse: 0.039866, planar_rmse: 0.057302 }
