scenario: config/scenarios/wide_channel.yaml
operator: keyboard_operator
seed: 23
flaws: 0.9
keys_typed: 67
mistakes:
- t_s: 0.02
  what: early contact
- t_s: 0.02
  what: brush
- t_s: 0.3
  what: stray tap
- t_s: 3.3
  what: pause
- t_s: 4.44
  what: brush
planned_final_box:
- 0.5117
- -0.0529
- -0.0515
recorded:
  duration_s: 9.78
  contact_phases:
  - face: 1
    start_s: 0.0
    end_s: 0.18
  - face: 1
    start_s: 0.22
    end_s: 2.96
  - face: 2
    start_s: 6.52
    end_s: 9.34
  final_box_error_m: 0.0238
  final_yaw_error_rad: 0.082
