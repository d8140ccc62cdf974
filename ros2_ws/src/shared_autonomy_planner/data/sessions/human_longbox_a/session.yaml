scenario: config/scenarios/long_box_slippery.yaml
operator: keyboard_operator
seed: 56
flaws: 0.5
keys_typed: 93
mistakes:
- t_s: 0.02
  what: wrong face first
- t_s: 4.86
  what: stray tap
planned_final_box:
- 0.4758
- -0.0585
- 0.4012
recorded:
  duration_s: 11.28
  contact_phases:
  - face: 1
    start_s: 1.76
    end_s: 2.34
  - face: 2
    start_s: 4.8
    end_s: 6.12
  - face: 1
    start_s: 8.36
    end_s: 10.82
  final_box_error_m: 0.0112
  final_yaw_error_rad: 0.341
