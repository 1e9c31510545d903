T_table_camera:
  position_m:
  - 0.05
  - 0.85
  - 0.55
  quat_wxyz:
  - 2.827394806045068e-17
  - -5.431374888303681e-17
  - -0.8870108331782218
  - 0.4617486132350339
camera: left
serial: '213622070002'
note: example values; replace by a ChArUco calibration
