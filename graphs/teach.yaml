# Teach run on the robot (thesis 4.2.1): drive with the keyboard, record the route as a teach record. Frames
# are kept only while the robot moves; each carries the command in force and the odometry. When the run ends,
# dich.teach_cache leaves the record's difference images in the user cache folder, so the repeat starts at once.
# Size: raw frames are 0.92 MB each at 640x480 colour, 27.6 MB/s at 30 fps (a 20 s drive: 553 MB); add
# --set storage=zstd to store them compressed (x1.1-2.4 smaller depending on the camera's noise, for ~1 ms more
# CPU per frame written and read: the figures are in docs/record-format.md).
#
#   ypspur-coordinator -p ROBOT.param &            # see plugins/tfrog/README.md
#   build/bin/dichflow run graphs/teach.yaml --set record=records/corridor-teach
dichflow: 1
name: teach
description: camera + keyboard -> T-Frog drive; camera + commands + odometry -> teach record
variables:
  record: ${cwd}/records/teach       # output teach record (refused if it exists, unless overwrite=true)
  overwrite: false
  storage: raw                   # frames as raw (0.92 MB per 640x480 colour frame: 553 MB for 20 s at 30 fps) or zstd (x1.1-2.4 smaller for ~1 ms more CPU a frame; docs/record-format.md)
  camera: "0"                    # /dev/video0 (or a path)
  width: 640
  height: 480
  fps: 30
  ypspur_library: ""             # "" = libypspur.so.14, then libypspur.so
  msq_key: 28741                 # ypspur-coordinator's --msq-key (decimal; 28741 = 0x7045)
  display: auto                  # camera window when a display exists
resources:
  robot:
    type: tfrog.robot
    params: {library: "${ypspur_library}", msq_key: "${msq_key}", max_v: 0.5, max_omega: 1.0}
stages:
  camera:
    type: io.camera
    params: {device: "${camera}", width: "${width}", height: "${height}", fps: "${fps}"}
  keys:
    type: teleop.keyboard
    keep_alive: false            # a teach run without images is useless: when the camera ends, the run ends (Esc still ends it too)
    params: {mode: terminal}
  drive:
    type: tfrog.drive
    params: {robot: robot}
  odometry:
    type: tfrog.odometry
    params: {robot: robot, rate: 30}
  recorder:
    type: record.writer
    params: {path: "${record}", overwrite: "${overwrite}", only_while_moving: true, camera: "${camera}", fps: "${fps}", storage: "${storage}"}
  teach_cache:                  # the teach difference images, computed while recording: the repeat starts at once
    type: dich.teach_cache
    params: {record: "${record}"}
  display:
    type: io.display
    params: {enabled: "${display}", window: teach}
connections:
  - keys.command -> drive.command
  - camera.image -> recorder.image
  - keys.command -> recorder.command
  - odometry.odometry -> recorder.odometry
  - recorder.recorded -> teach_cache.image
  - {from: camera.image, to: display.image, queue: latest, capacity: 1}
