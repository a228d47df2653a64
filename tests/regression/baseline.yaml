# Regression baseline of the case matrix (tests/regression, docs/sweeps.md).
# Written by `dvio matrix --write-baseline`: regenerate it with scripts/regenerate-baseline.sh
# rather than editing the numbers.  A case regresses when it used to succeed and now fails, or
# when its xy_rmse (the paper's RMSE(X-Y) = (RMSE X + RMSE Y) / 2, m) exceeds the value here by
# more than `tolerance` (a fraction; a scenario's own `tolerance` wins).  `cases: all` runs every
# configs/caseNN.yaml.  A scenario with `data:` runs on those recordings (paths relative to this
# file's folder; skipped where they are absent); `n/a`: the case does not apply to them; a failed
# case's `fail_time` regresses when it fails earlier by more than the tolerance.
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
  akit-seg1:
    data: [../../../shared/data/akit-snapir/seg1]
    tolerance: 0.1
    cases: all
    expect:
      case01: { status: n/a }
      case02: { status: n/a }
      case03: { status: n/a }
      case04: { status: n/a }
      case05: { status: n/a }
      case06: { status: ok, xy_rmse: 1.745150, planar_rmse: 2.507949 }
      case07: { status: n/a }
      case08: { status: n/a }
      case09: { status: n/a }
      case10: { status: n/a }
      case11: { status: n/a }
  akit-seg2:
    data: [../../../shared/data/akit-snapir/seg2]
    tolerance: 0.1
    cases: all
    expect:
      case01: { status: n/a }
      case02: { status: n/a }
      case03: { status: n/a }
      case04: { status: n/a }
      case05: { status: n/a }
      case06: { status: ok, xy_rmse: 1.263089, planar_rmse: 2.003468 }
      case07: { status: n/a }
      case08: { status: n/a }
      case09: { status: n/a }
      case10: { status: n/a }
      case11: { status: n/a }
  akit-seg3:
    data: [../../../shared/data/akit-snapir/seg3]
    tolerance: 0.1
    cases: all
    expect:
      case01: { status: n/a }
      case02: { status: n/a }
      case03: { status: n/a }
      case04: { status: n/a }
      case05: { status: n/a }
      case06: { status: ok, xy_rmse: 1.046964, planar_rmse: 1.630550 }
      case07: { status: n/a }
      case08: { status: n/a }
      case09: { status: n/a }
      case10: { status: n/a }
      case11: { status: n/a }
  euroc:
    data: [euroc:../../../shared/data/euroc-v1-01-micro]
    tolerance: 0.1
    cases: all
    expect:
      case01: { status: n/a }
      case02: { status: n/a }
      case03: { status: n/a }
      case04: { status: n/a }
      case05: { status: n/a }
      case06: { status: n/a }
      case07: { status: failed, fail_time: 29.20 }
      case08: { status: failed, fail_time: 29.20 }
      case09: { status: n/a }
      case10: { status: n/a }
      case11: { status: failed, fail_time: 39.90 }
