# A scripted drive in the simulated corridor: about 10 s of simulated time (3 m at 0.3 m/s with a small
# lane change), printing the true pose of every frame. Runs as fast as the CPU renders; ends by itself at the
# end of the route (sim.route_driver sends stop, sim.drive ends the run once the robot is at rest).
#
#   build/bin/dichflow run graphs/sim/drive_demo.yaml
#   build/bin/dichflow run graphs/sim/drive_demo.yaml --set light=0.5 --set v=0.5
dichflow: 1
name: sim_drive_demo
description: Pure-pursuit drive along waypoints in the simulated corridor, printing the ground-truth pose.
variables:
  world: ../../plugins/sim/worlds/corridor.yaml
  route: "1.5,0; 3.0,0; 4.5,0.3"
  v: 0.3
  light: 1.0
settings:
  # Lockstep: frame k+1 is simulated only after frame k's command reached sim.drive (reproducible runs).
  max_frames_in_flight: 1
resources:
  world:
    type: sim.world
    params: {world: "${world}", light: "${light}", seed: 1}
stages:
  camera:
    type: sim.camera
    params: {world: world, frames: 600}   # a cap only: the route ends the run after about 10 s (300 frames)
  route:
    type: sim.route_driver
    params: {waypoints: "${route}", v: "${v}", lookahead: 0.6}
  drive:
    type: sim.drive
    params: {world: world}
  show:
    type: test.print
connections:
  - camera.pose -> route.pose
  - route.command -> drive.command
  - camera.pose -> show.in
