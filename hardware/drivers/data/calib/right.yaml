T_table_camera:
  position_m:
  - 0.05
  - -0.85
  - 0.55
  quat_wxyz:
  - 0.46174861323503386
  - -0.8870108331782217
  - -0.0
  - -0.0
camera: right
serial: '213622070003'
note: example values; replace by a ChArUco calibration
