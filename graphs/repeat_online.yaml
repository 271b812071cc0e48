# Online repeat on the robot (thesis 4.2.2, Fig 4.5): live camera (newest frame kept, older dropped) -> DICH
# perception (shared subgraph) -> steering -> T-Frog drive, with the teach record as a resource. The repeat
# run is recorded too. Stages work as a pipeline: different frames in different stages at once.
#
#   ypspur-coordinator -p ROBOT.param &
#   build/bin/dichflow run graphs/repeat_online.yaml --set teach=records/corridor-teach --stats
dichflow: 1
name: repeat-online
description: camera -> difference images -> aROIs -> pairing -> shift -> steering -> T-Frog drive
variables:
  teach: ${cwd}/records/teach        # teach record (graphs/teach.yaml)
  record: ${cwd}/records/repeat      # this run, recorded
  overwrite: false
  storage: raw                   # frames as raw (0.92 MB per 640x480 colour frame: 553 MB for 20 s at 30 fps) or zstd (x1.1-2.4 smaller for ~1 ms more CPU a frame; docs/record-format.md)
  output: ${cwd}/out/repeat-online   # maps and estimates of this run
  camera: "0"
  width: 640
  height: 480
  fps: 30
  ypspur_library: ""
  msq_key: 28741
  initial: start_of_route        # or global_search: find the place along the route first (kidnapped robot)
  preset: default               # or thesis: Table 5.1 behaviour (lambda trend, Eq. 3.16) to compare (docs/dich.md)
  display: auto
resources:
  robot:
    type: tfrog.robot
    params: {library: "${ypspur_library}", msq_key: "${msq_key}", max_v: 0.5, max_omega: 1.0}
  teach_memory:
    type: dich.teach_memory
    params: {record: "${teach}"}
include:
  - file: dich/perception.yaml
    as: dich
    with: {initial: "${initial}", preset: "${preset}"}
stages:
  camera:
    type: io.camera
    params: {device: "${camera}", width: "${width}", height: "${height}", fps: "${fps}"}
  steering:
    type: steering.dich          # thesis rule: v = 0.3 m/s, omega = -sign(h) * 0.1 rad/s; stops when lost or at the end
  drive:                         # it and every stage it waits for run ahead of the rest (docs/architecture.md)
    control_path: true
    type: tfrog.drive
    params: {robot: robot}
  odometry:                      # auxiliary (never ends by itself): the run ends when the camera ends
    type: tfrog.odometry
    params: {robot: robot, rate: 30}
  recorder:
    type: record.writer
    params: {path: "${record}", overwrite: "${overwrite}", camera: "${camera}", fps: "${fps}", storage: "${storage}"}
  report:
    type: dich.report
    params: {memory: teach_memory, output: "${output}", title: repeat-online}
  display:
    type: io.display
    params: {enabled: "${display}", window: repeat}
  difference_view:
    type: dich.difference_view
  difference_display:
    type: io.display
    params: {enabled: "${display}", window: difference images}
connections:
  - {from: camera.image, to: dich.image, queue: latest, capacity: 1}
  - dich.estimate -> steering.estimate
  - steering.command -> drive.command
  # Side branches behind bounded queues: overloaded, they drop their oldest frames (counted in --stats) instead
  # of holding frame slots that the camera, and so the motor commands, wait for.
  - {from: camera.image, to: recorder.image, queue: latest, capacity: 8}
  - {from: steering.command, to: recorder.command, queue: latest, capacity: 8}
  - odometry.odometry -> recorder.odometry
  - odometry.odometry -> dich.odometry   # the wheels' speed: evidence of the rate along the route beside the images
  - {from: dich.pairing, to: report.pairing, queue: latest, capacity: 8}
  - {from: dich.shift, to: report.shift, queue: latest, capacity: 8}
  - {from: camera.image, to: display.image, queue: latest, capacity: 1}
  - {from: dich.difference, to: difference_view.difference, queue: latest, capacity: 1}
  - {from: difference_view.image, to: difference_display.image, queue: latest, capacity: 1}
