scenario: config/scenarios/wide_channel.yaml
operator: keyboard_operator
seed: 21
flaws: 0.5
keys_typed: 74
mistakes:
- t_s: 0.02
  what: brush
- t_s: 0.82
  what: stray tap
- t_s: 2.3
  what: late release
- t_s: 3.16
  what: pause
planned_final_box:
- 0.5194
- -0.0987
- 0.0392
recorded:
  duration_s: 11.06
  contact_phases:
  - face: 1
    start_s: 0.0
    end_s: 0.22
  - face: 1
    start_s: 0.7
    end_s: 2.84
  - face: 2
    start_s: 8.04
    end_s: 10.76
  final_box_error_m: 0.0854
  final_yaw_error_rad: -0.433
