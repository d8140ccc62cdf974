scenario: config/scenarios/around_wall.yaml
operator: keyboard_operator
seed: 42
flaws: 0.9
keys_typed: 70
mistakes:
- t_s: 4.44
  what: stray tap
planned_final_box:
- 0.5185
- -0.0478
- -0.0419
recorded:
  duration_s: 7.06
  contact_phases:
  - face: 1
    start_s: 0.0
    end_s: 1.88
  - face: 2
    start_s: 4.22
    end_s: 6.66
  final_box_error_m: 0.0408
  final_yaw_error_rad: 0.125
