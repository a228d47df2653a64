# Visual MSCKF update (paper §III.E), shared by every visual case of Table I (1-5, 7-10): the paper
# used identical MSCKF parameters in all its runs.  The sliding window (cases without keyframes) is
# the published implementation's 15 clones, the same size as the keyframe window (keyframe.yaml).
plugins:
  visual_msckf:
    sigma_px: 1.0               # px at the tracking resolution (the simulator's pixel noise)
    max_clones: 15              # sliding window when the keyframe plugin is not configured
