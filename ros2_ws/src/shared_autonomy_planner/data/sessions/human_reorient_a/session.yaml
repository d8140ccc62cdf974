scenario: config/scenarios/open_reorient.yaml
operator: keyboard_operator
seed: 31
flaws: 0.5
keys_typed: 70
mistakes:
- t_s: 0.02
  what: wrong face first
- t_s: 2.44
  what: early contact
- t_s: 2.44
  what: brush
- t_s: 6.72
  what: pause
- t_s: 8.58
  what: early contact
- t_s: 10.36
  what: slip
planned_final_box:
- 0.4775
- 0.0347
- 0.2728
recorded:
  duration_s: 11.06
  contact_phases:
  - face: 1
    start_s: 1.42
    end_s: 1.94
  - face: 1
    start_s: 2.58
    end_s: 2.86
  - face: 2
    start_s: 4.2
    end_s: 4.88
  - face: 2
    start_s: 4.9
    end_s: 6.38
  final_box_error_m: 0.0623
  final_yaw_error_rad: 0.724
