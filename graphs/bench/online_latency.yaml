# Latency from camera frame to motor command in the online repeat network, without a robot: a repeat record
# replayed at its recorded rate (30 fps) stands in for the camera (newest frame kept, as for a live camera),
# the T-Frog sink drives the stand-in libypspur built by the tests (or a real coordinator: set ypspur_library and
# msq_key). As on the robot (graphs/repeat_online.yaml), the run is recorded and reported beside the control path,
# behind bounded queues; the drive is marked as the control path.
#   build/bin/dichflow run graphs/bench/online_latency.yaml --set teach=... --set repeat=... \
#       --set ypspur_library=build/ypspur-standin/libypspur.so --stats
# The figure is the drive sink's end-to-end latency (p99) in the --stats table; scripts/bench-latency.sh runs it
# round after round, idle or beside busy processes (--load N).
dichflow: 1
name: online-latency
variables:
  teach: ${cwd}/records/teach
  repeat: ${cwd}/records/repeat
  record: ${cwd}/out/online-latency/record   # this run, recorded (overwritten)
  output: ${cwd}/out/online-latency/report   # its report
  storage: raw           # the recording's frames as raw (0.92 MB per 640x480 colour frame) or zstd (x1.1-2.4 smaller for ~1 ms more CPU a frame)
  ypspur_library: ""
  msq_key: 28741
  control_path: true     # false: the drive's path runs on the TBB workers with the side branches, to compare
  control_nice: -10      # settings.control_nice; 0: its own threads at the normal priority
settings:
  control_nice: "${control_nice}"
resources:
  robot:
    type: tfrog.robot
    params: {library: "${ypspur_library}", msq_key: "${msq_key}", command_timeout: 1.0}
  teach_memory:
    type: dich.teach_memory
    params: {record: "${teach}"}
include:
  - file: ../dich/perception.yaml
    as: dich
stages:
  camera:
    type: record.reader
    pace: recorded
    params: {path: "${repeat}", progress: off}
  steering:
    type: steering.dich
    params: {stop_graph_at_end: false}
  drive:
    type: tfrog.drive
    control_path: "${control_path}"
    params: {robot: robot}
  recorder:
    type: record.writer
    params: {path: "${record}", overwrite: true, fps: 30, storage: "${storage}"}
  report:
    type: dich.report
    params: {memory: teach_memory, output: "${output}", title: online-latency}
connections:
  - {from: camera.image, to: dich.image, queue: latest, capacity: 1}
  - dich.estimate -> steering.estimate
  - steering.command -> drive.command
  - {from: camera.image, to: recorder.image, queue: latest, capacity: 8}
  - {from: steering.command, to: recorder.command, queue: latest, capacity: 8}
  - {from: dich.pairing, to: report.pairing, queue: latest, capacity: 8}
  - {from: dich.shift, to: report.shift, queue: latest, capacity: 8}
