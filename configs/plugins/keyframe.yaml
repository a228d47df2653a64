# Keyframe selection and marginalization (paper §III.F, Fig. 3): cases 1, 2, 5, 7, 9 of Table I.
plugins:
  keyframe:
    min_features: 50            # tracked features a keyframe needs
    min_translation: 0.1        # m since the last keyframe (filter estimate)
    translation_mode: horizontal
    min_lost_ratio: 0.1         # fraction of the features gone ...
    lost_reference: keyframe    # ... since the last keyframe (see plugins/keyframe/keyframe_policy.hpp)
    max_keyframes: 15           # window (the published setting)
