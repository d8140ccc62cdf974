scenario: config/scenarios/open_reorient.yaml
operator: keyboard_operator
seed: 32
flaws: 0.9
keys_typed: 47
mistakes:
- t_s: 0.02
  what: pause
- t_s: 2.18
  what: early contact
- t_s: 4.18
  what: early contact
planned_final_box:
- 0.4753
- 0.0318
- 0.3471
recorded:
  duration_s: 5.0
  contact_phases:
  - face: 2
    start_s: 0.0
    end_s: 1.7
  final_box_error_m: 0.0446
  final_yaw_error_rad: 0.583
