scenario: config/scenarios/around_wall.yaml
operator: keyboard_operator
seed: 41
flaws: 0.5
keys_typed: 71
mistakes:
- t_s: 0.02
  what: early contact
planned_final_box:
- 0.5192
- -0.0731
- -0.2293
recorded:
  duration_s: 7.88
  contact_phases:
  - face: 1
    start_s: 0.0
    end_s: 1.72
  - face: 2
    start_s: 4.24
    end_s: 7.38
  final_box_error_m: 0.0222
  final_yaw_error_rad: -0.025
