# DexMove hardware configuration (example). Check it with: dexmove hw check hardware/drivers/data/example_rig.yaml
# Lengths in metres, angles in degrees (rpy_deg: roll, pitch, yaw about the fixed x, y, z axes), times as named.
# Relative paths start at this file's folder. Table frame: origin at the table top's centre, x away from
# the robot, y to its left, z up.
name: lab_rig

arm:
  type: franka_fr3                 # Franka FR3 through franky-control (pip install 'dexmove[hardware]')
  address: 172.16.0.2              # FCI address
  relative_dynamics_factor: 0.1    # fraction of the robot's velocity/acceleration/jerk limits
  base_in_table: {position_m: [-0.55, 0.0, 0.0], rpy_deg: [0, 0, 0]}   # T_table_base
  wrist_in_flange: {position_m: [0.0, 0.0, 0.0], rpy_deg: [0, 0, 0]}   # the hand's flange in franky's EE frame

hand:
  type: allegro_v4_can             # Allegro Hand V4 (right) over CAN, 1 Mbit/s
  interface: socketcan             # socketcan | pcan | kvaser | slcan | virtual | udp_multicast
  channel: can0
  device_id: 0
  period_ms: 3                     # joint-state streaming period (333 Hz)
  zero_offsets_deg: [0, 0, 0, 0,  0, 0, 0, 0,  0, 0, 0, 0,  0, 0, 0, 0]   # or zero_offsets_file: calib/hand_zero.yaml

cameras:
  - name: elbow
    type: realsense
    serial: "213622070001"
    extrinsics: {position_m: [-0.55, 0.0, 0.95], rpy_deg: [-150, 0, -90]}   # T_table_camera (OpenCV optical)
  - name: left
    type: realsense
    serial: "213622070002"
    extrinsics_file: calib/left.yaml     # written by hardware.calibration.charuco.write_extrinsics
  - name: right
    type: realsense
    serial: "213622070003"
    extrinsics_file: calib/right.yaml

tactile:
  type: tactile_usb                # the four fingertip cameras (hardware.drivers.tactile_usb)
  options: {config: tactile.yaml}  # passed to that driver: its per-finger device mapping file

tracker:
  type: aruco
  cameras: [elbow, left, right]
  dictionary: DICT_4X4_50
  planar: true                     # objects rest on the table: report (x, y, z, yaw)
  objects:
    - name: book
      rest_height_m: 0.015         # object origin above the table when resting
      markers:                     # id, side of the black square, pose on the object (z out of the face)
        - {id: 0, size_m: 0.04, pose_in_object: {position_m: [0.0, 0.0, 0.015]}}
        - {id: 1, size_m: 0.04, pose_in_object: {position_m: [0.105, 0.0, 0.0], rpy_deg: [90, 0, 90]}}

safety:
  mode: clamp                      # clamp | refuse out-of-limit commands
  workspace_lower_m: [-0.6, -0.55, 0.0]
  workspace_upper_m: [0.6, 0.55, 0.6]
  max_wrist_speed_m_s: 0.25
  max_wrist_angular_speed_deg_s: 86
  max_joint_speed_deg_s: 400
  stale_after_ms: 100              # sensor data older than this holds and stops the robot
  estop_file: /tmp/dexmove-estop.json   # `dexmove hw stop` writes this latch (relative: from this folder)
