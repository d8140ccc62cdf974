scenario: config/scenarios/fig4_channel.yaml
operator: keyboard_operator
seed: 11
flaws: 0.5
keys_typed: 60
mistakes:
- t_s: 0.02
  what: pause
- t_s: 2.02
  what: early contact
- t_s: 2.02
  what: brush
- t_s: 2.34
  what: slip
- t_s: 4.72
  what: brush
planned_final_box:
- 0.4989
- -0.0877
- -0.4327
recorded:
  duration_s: 7.76
  contact_phases:
  - face: 1
    start_s: 0.0
    end_s: 0.24
  - face: 1
    start_s: 0.28
    end_s: 0.88
  - face: 1
    start_s: 1.08
    end_s: 2.42
  - face: 2
    start_s: 5.2
    end_s: 7.56
  final_box_error_m: 0.0188
  final_yaw_error_rad: -0.007
