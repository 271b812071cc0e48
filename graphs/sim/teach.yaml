# Simulated teach run: a scripted drive along the corridor, recorded as a teach record exactly as on the robot
# (graphs/teach.yaml), plus the true path for plots and ground truth.
#
#   build/bin/dichflow run graphs/sim/teach.yaml --set record=out/sim/teach --set overwrite=true
dichflow: 1
name: sim-teach
description: Scripted teach drive in the simulated corridor -> teach record + true path.
variables:
  world: ../../plugins/sim/worlds/corridor.yaml
  route: "1.5,0; 21.5,0"        # 20 m down the middle of the corridor
  v: 0.3                        # Table 5.1
  light: 1.0
  fov: 60                       # camera horizontal field of view, deg (the repeat must use the same)
  seed: 1
  record: ${cwd}/out/sim/teach   # the teach record directory (relative paths given with --set: to the current directory)
  overwrite: false              # refuse to replace an existing record unless told
  storage: raw                   # frames as raw (0.92 MB per 640x480 colour frame: 553 MB for 20 s at 30 fps) or zstd (x1.1-2.4 smaller for ~1 ms more CPU a frame; docs/record-format.md)
  frames: 3000                  # safety cap (100 s); the route ends the run first
  camera_width: 640
  camera_height: 480
settings:
  max_frames_in_flight: 1       # lockstep: frame k+1 is simulated after frame k's command reached the drive
resources:
  world:
    type: sim.world
    params: {world: "${world}", light: "${light}", seed: "${seed}", width: "${camera_width}", height: "${camera_height}",
             fov: "${fov}"}
stages:
  camera:
    type: sim.camera
    params: {world: world, frames: "${frames}"}
  route:
    type: sim.route_driver
    params: {waypoints: "${route}", v: "${v}"}
  drive:
    type: sim.drive
    params: {world: world}
  recorder:
    type: record.writer
    params: {path: "${record}", overwrite: "${overwrite}", camera: "sim.camera ${camera_width}x${camera_height} ${fov}deg", fps: 30, only_while_moving: true, storage: "${storage}"}
  teach_cache:                  # the teach difference images, computed while recording: the repeat starts at once
    type: dich.teach_cache
    params: {record: "${record}"}
  true_path:
    type: io.csv
    params: {path: "${record}-path.csv"}
connections:
  - camera.pose -> route.pose
  - route.command -> drive.command
  - camera.image -> recorder.image
  - route.command -> recorder.command
  - camera.odometry -> recorder.odometry
  - camera.pose -> true_path.in
  - recorder.recorded -> teach_cache.image
