# Pressure (depth) update (paper §III.D, Eq. 6), shared by every case of Table I that uses it.
plugins:
  pressure:
    sigma: 0.01                 # m (100 Pa; case06.yaml states the same)
