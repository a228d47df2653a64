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
      case01: { status: ok, xy_rmse: 0.056672, planar_rmse: 0.084502 }
      case02: { status: ok, xy_rmse: 0.056880, planar_rmse: 0.084832 }
      case03: { status: ok, xy_rmse: 0.247714, planar_rmse: 0.350600 }
      case04: { status: ok, xy_rmse: 0.251396, planar_rmse: 0.356064 }
      case05: { status: ok, xy_rmse: 0.112499, planar_rmse: 0.184592 }
      case06: { status: ok, xy_rmse: 0.203639, planar_rmse: 0.292384 }
      case07: { status: failed }
      case08: { status: failed }
      case09: { status: failed }
      case10: { status: failed }
      case11: { status: ok, xy_rmse: 0.813455, planar_rmse: 1.222633 }
  render:
    seeds: "1"
    duration: 40
    camera: render
    cases: [case01]
    timeout: 170
    expect:
      case01: { status: ok, xy_rmse: 0.040095, planar_rmse: 0.058272 }
