# DVL velocity update (paper §III.C, Eq. 5) with the parameters every case of Table I shares;
# a case that uses the DVL includes this file (configs/caseNN.yaml: `include: [..., plugins/dvl_velocity.yaml]`).
# Its noise is the recording's (meta.yaml noise.dvl_velocity_sigma; `sigma:` here overrides it).
plugins:
  dvl_velocity: {}
