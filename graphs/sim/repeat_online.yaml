# Simulated online repeat: the shared DICH perception subgraph + steering + the simulated drive, closing the
# loop as on the robot (graphs/repeat_online.yaml swaps sim.camera/sim.drive for io.camera/tfrog.drive and
# nothing else), starting from a chosen pose. Writes the DICH maps, the path plot and summaries.
#
#   converge (the default): start 0.4 m to the side and 10 degrees off
#   maintain:               --set start_y=0 --set start_theta_deg=0
#   evening:                --set light=0.5   (teach was in full light)
dichflow: 1
name: sim-repeat
description: Closed-loop repeat in the simulator -> similarity/shift maps, path plot, lateral error, summaries.
variables:
  world: ../../plugins/sim/worlds/corridor.yaml
  teach: ../../out/sim/teach    # teach record from graphs/sim/teach.yaml; its true path is ${teach}-path.csv
  output: ../../out/sim/repeat
  light: 1.0
  seed: 2
  start_x: 1.5
  start_y: 0.4                  # m, left of the route
  start_theta_deg: 10           # deg, counter-clockwise (towards the left)
  frames: 4000
  initial: start_of_route
settings:
  max_frames_in_flight: 1
resources:
  world:
    type: sim.world
    params: {world: "${world}", light: "${light}", seed: "${seed}", start_x: "${start_x}", start_y: "${start_y}",
             start_theta_deg: "${start_theta_deg}"}
  teach_memory:
    type: dich.teach_memory
    params: {record: "${teach}"}
include:
  - file: ../dich/perception.yaml
    as: dich
    with: {initial: "${initial}"}
stages:
  camera:
    type: sim.camera
    params: {world: world, frames: "${frames}"}
  steering:
    type: steering.dich
  drive:
    type: sim.drive
    params: {world: world, end_on_stop: false}   # steering stops the robot when lost too; it ends the run at the end of route
  truth:
    type: sim.ground_truth
    params: {teach: "${teach}-path.csv"}
  truth_csv:
    type: io.csv
    params: {path: "${output}/ground_truth.csv"}
  report:
    type: dich.report
    params: {memory: teach_memory, output: "${output}", ground_truth: "${output}/ground_truth.csv", title: sim-repeat}
  route_report:
    type: sim.route_report
    params: {teach: "${teach}-path.csv", output: "${output}", title: sim-repeat}
connections:
  - camera.image -> dich.image
  - dich.estimate -> steering.estimate
  - steering.command -> drive.command
  - camera.pose -> truth.pose
  - truth.ground_truth -> truth_csv.in
  - dich.pairing -> report.pairing
  - dich.shift -> report.shift
  - camera.pose -> route_report.pose
  - truth.ground_truth -> route_report.ground_truth
