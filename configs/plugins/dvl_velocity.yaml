# DVL velocity update (paper §III.C, Eq. 5) with the parameters every case of Table I shares;
# a case that uses the DVL includes this file (configs/caseNN.yaml: `include: [..., plugins/dvl_velocity.yaml]`).
plugins:
  dvl_velocity:
    sigma: [0.05, 0.05, 0.05]   # m/s (the simulated unit's horizontal noise; case06.yaml states the same)
