scenario: config/scenarios/long_box_slippery.yaml
operator: keyboard_operator
seed: 60
flaws: 0.9
keys_typed: 77
mistakes:
- t_s: 0.02
  what: pause
- t_s: 1.08
  what: wrong face first
- t_s: 6.16
  what: stray tap
- t_s: 8.12
  what: brush
- t_s: 10.02
  what: stopping short
- t_s: 10.02
  what: slip
planned_final_box:
- 0.4638
- -0.0243
- -0.0752
recorded:
  duration_s: 10.94
  contact_phases:
  - face: 1
    start_s: 1.86
    end_s: 2.38
  - face: 2
    start_s: 5.06
    end_s: 6.88
  - face: 2
    start_s: 7.1
    end_s: 7.3
  - face: 1
    start_s: 8.96
    end_s: 9.64
  - face: 1
    start_s: 9.96
    end_s: 10.36
  final_box_error_m: 0.0558
  final_yaw_error_rad: -0.465
