# Simulated online repeat: the shared DICH perception subgraph + steering + the simulated drive, closing the
# loop as on the robot (graphs/repeat_online.yaml swaps sim.camera/sim.drive for io.camera/tfrog.drive and
# nothing else), starting from a chosen pose. Writes the DICH maps, the path plot and summaries.
#
#   build/bin/dichflow run graphs/sim/teach.yaml --set record=out/sim/teach --set overwrite=true   (once)
#   converge (the default): start 0.4 m to the left and 10 degrees off (towards the left)
#   maintain:               --set start_y=0 --set start_theta_deg=0
#   evening:                --set light=0.5   (teach was in full light)
# Outputs in ${output}: navigation.yaml (sim.route_report: converged_after, max_lateral_error_after,
# remaining_to_end ...), path.png, lateral_error.png, repeat_path.csv; summary.yaml, similarity_map.png,
# shift_map.png, estimates.csv, evaluation.csv (dich.report vs the simulator's truth); ground_truth.csv,
# steering_input.csv, commands.csv. Checked by tests/sim_navigation (ctest -L sim).
dichflow: 1
name: sim-repeat
description: Closed-loop repeat in the simulator -> similarity/shift maps, path plot, lateral error, summaries.
variables:
  world: ../../plugins/sim/worlds/corridor.yaml
  teach: ${cwd}/out/sim/teach    # teach record from graphs/sim/teach.yaml; its true path is ${teach}-path.csv
  output: ${cwd}/out/sim/repeat
  light: 1.0
  fov: 60                       # deg; camera, fov and size must be the teach run's
  camera_width: 640
  camera_height: 480
  seed: 2
  start_x: 1.5
  start_y: 0.4                  # m, left of the route
  start_theta_deg: 10           # deg, counter-clockwise (towards the left)
  frames: 4000
  initial: start_of_route
  preset: default               # or thesis: Table 5.1 behaviour (lambda trend, Eq. 3.16) to compare (docs/dich.md)
  # The repeat is a different run from the teach: sensor noise on the camera and a drive whose true motion
  # differs from the commanded one (the right wheel travels 0.5 % more, the left 0.5 % less than commanded:
  # commanded straight, the robot curves left at 0.0075 rad/s and would be ~5 m off after 20 m without
  # steering). The teach (graphs/sim/teach.yaml) has neither. Set both to 0 for an ideal repeat.
  noise: 2                      # camera sensor noise sigma, 8-bit levels
  drive_scale_left: -0.005
  drive_scale_right: 0.005
  # Tuned for closed-loop use; the thesis defaults stay in graphs/dich/perception.yaml and the libraries.
  # With them the robot wandered up to 1.3 m off the route (through the wall) and never converged.
  shift_w_r: 2                  # Table 5.1: 20. Summing 20 pairs (3.3 s of driving) makes the shift lag the
                                # robot's turns by ~1.7 s; at 0.1 rad/s bang-bang the heading overshoots by
                                # ~10 deg and the loop oscillates with growing amplitude. 2 pairs: 0.17 s lag.
  peak_search: 64               # px; see the `peak` stage
settings:
  max_frames_in_flight: 1
resources:
  world:
    type: sim.world
    params: {world: "${world}", light: "${light}", seed: "${seed}", start_x: "${start_x}", start_y: "${start_y}",
             start_theta_deg: "${start_theta_deg}", noise: "${noise}", fov: "${fov}",
             width: "${camera_width}", height: "${camera_height}", drive_scale_left: "${drive_scale_left}",
             drive_scale_right: "${drive_scale_right}"}
  teach_memory:
    type: dich.teach_memory
    params: {record: "${teach}"}
include:
  - file: ../dich/perception.yaml
    as: dich
    with: {initial: "${initial}", preset: "${preset}", shift_w_r: "${shift_w_r}"}
stages:
  camera:
    type: sim.camera
    params: {world: world, frames: "${frames}"}
  # Eq. 3.17 (weighted mean over +-epsilon around the PREVIOUS shift) sticks to a local maximum near the old
  # value while the true shift moves away (measured: heading 10 deg off, 0.8 m left, likelihood peak at +64 px,
  # Eq. 3.17 settles at -3 px): the robot keeps turning the wrong way and leaves the corridor, most often in the
  # evening run. The peak of the same summed likelihood cannot stick. |h| <= 64 px (16 deg at 60 deg fov):
  # beyond that, blocks near the image edge give spurious maxima (seen at -183 px with noise at light 0.5).
  peak:
    type: steering.shift_peak
    params: {search: "${peak_search}"}
  steering:
    type: steering.dich           # thesis mode, Table 5.1: v 0.3 m/s, omega -sign(h) * 0.1 rad/s, dead zone 2 px
  drive:
    type: sim.drive
    params: {world: world, end_on_stop: false}   # steering stops the robot when lost too; it ends the run at the end of route
  truth:
    type: sim.ground_truth
    params: {teach: "${teach}-path.csv", fov: "${fov}"}
  truth_csv:
    type: io.csv
    params: {path: "${output}/ground_truth.csv"}
  steering_csv:
    type: io.csv
    params: {path: "${output}/steering_input.csv"}   # the estimates steering acted on (after shift_peak)
  command_csv:
    type: io.csv
    params: {path: "${output}/commands.csv"}
  report:
    type: dich.report
    params: {memory: teach_memory, output: "${output}", ground_truth: "${output}/ground_truth.csv",
             ground_truth_from_run: true, title: sim-repeat}
  route_report:
    type: sim.route_report
    params: {teach: "${teach}-path.csv", output: "${output}", title: sim-repeat}   # -> navigation.yaml
connections:
  - camera.image -> dich.image
  - camera.odometry -> dich.odometry   # the wheels' speed: evidence of the rate along the route beside the images
  - dich.estimate -> peak.estimate
  - dich.shift -> peak.shift
  - peak.estimate -> steering.estimate
  - steering.command -> drive.command
  - peak.estimate -> steering_csv.in
  - steering.command -> command_csv.in
  - camera.pose -> truth.pose
  - truth.ground_truth -> truth_csv.in
  - dich.pairing -> report.pairing
  - dich.shift -> report.shift
  - camera.pose -> route_report.pose
  - truth.ground_truth -> route_report.ground_truth
