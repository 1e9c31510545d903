# Fingertip cameras of the example rig (format: hardware/drivers/tactile_usb.py). Replace the devices by
# your cameras' /dev/v4l/by-id/... paths; the depth table comes from `dexmove tactile calibrate`.
lut: calib/tactile_lut.json
fingers:
  index: {device: 0}
  middle: {device: 2}
  ring: {device: 4}
  thumb: {device: 6}
fps: 120
stale_after_s: 0.1
