scenario: config/scenarios/fig4_channel.yaml
operator: keyboard_operator
seed: 12
flaws: 0.8
keys_typed: 87
mistakes:
- t_s: 0.02
  what: pause
- t_s: 2.92
  what: wrong face first
- t_s: 5.08
  what: early contact
- t_s: 6.66
  what: stray tap
- t_s: 8.86
  what: late release
- t_s: 11.66
  what: stopping short
planned_final_box:
- 0.4665
- -0.0499
- 0.4279
recorded:
  duration_s: 11.4
  contact_phases:
  - face: 2
    start_s: 1.42
    end_s: 1.84
  - face: 1
    start_s: 3.78
    end_s: 6.46
  - face: 2
    start_s: 8.7
    end_s: 10.18
  final_box_error_m: 0.1386
  final_yaw_error_rad: -0.979
