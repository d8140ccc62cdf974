scenario: config/scenarios/fig4_channel.yaml
operator: keyboard_operator
seed: 13
flaws: 1.0
keys_typed: 66
mistakes:
- t_s: 0.02
  what: brush
- t_s: 0.64
  what: stray tap
- t_s: 2.38
  what: late release
- t_s: 3.46
  what: pause
- t_s: 7.58
  what: stopping short
planned_final_box:
- 0.4801
- -0.085
- -0.1184
recorded:
  duration_s: 10.5
  contact_phases:
  - face: 1
    start_s: 0.0
    end_s: 0.16
  - face: 1
    start_s: 0.58
    end_s: 3.16
  - face: 2
    start_s: 7.54
    end_s: 9.96
  final_box_error_m: 0.0585
  final_yaw_error_rad: -0.639
