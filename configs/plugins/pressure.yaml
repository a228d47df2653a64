# Pressure (depth) update (paper §III.D, Eq. 6), shared by every case of Table I that uses it.
# Its noise is the recording's (meta.yaml noise.pressure_sigma in Pa; `sigma:` in m overrides it).
plugins:
  pressure: {}
