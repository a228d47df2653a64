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
      case01: { status: ok, xy_rmse: 0.054452, planar_rmse: 0.080699 }
      case02: { status: ok, xy_rmse: 0.054654, planar_rmse: 0.081016 }
      case03: { status: ok, xy_rmse: 0.236809, planar_rmse: 0.335227 }
      case04: { status: ok, xy_rmse: 0.237527, planar_rmse: 0.336237 }
      case05: { status: ok, xy_rmse: 0.097097, planar_rmse: 0.155528 }
      case06: { status: ok, xy_rmse: 0.203639, planar_rmse: 0.292384 }
      case07: { status: failed }
      case08: { status: failed }
      case09: { status: failed }
      case10: { status: failed }
      case11: { status: ok, xy_rmse: 0.805258, planar_rmse: 1.212714 }
  render:
    seeds: "1"
    duration: 40
    camera: render
    cases: [case01]
    timeout: 170
    expect:
      case01: { status: ok, xy_rmse: 0.036386, planar_rmse: 0.051571 }
