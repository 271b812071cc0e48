# DICH on the real "Corridor" data (two traversals, 160x120 fisheye JPEGs; see ../shared/data/corridor):
# ref = teach, query = repeat, scored against the ground-truth ranges. Frames are far apart (a slow camera),
# so tau = 1: each difference image spans two consecutive frames, i.e. one place.
dichflow: 1
name: corridor-localize
variables:
  data: ../../../shared/data/corridor
  output: ../../out/corridor
  initial: start_of_route

resources:
  teach_memory:
    type: dich.teach_memory
    params: {record: "${data}/ref", fps: 1, tau: 1, width: 160, height: 120}

include:
  - file: ../dich/perception.yaml
    as: dich
    with: {tau: 1, width: 160, height: 120, alpha: 8, beta: 6, w_r: 10, w_t: 20, lambda: 0.9, w_c: 8, initial: "${initial}"}

stages:
  query:
    type: io.images
    params: {path: "${data}/query", fps: 1}
  report:
    type: dich.report
    params: {memory: teach_memory, output: "${output}", ground_truth: "${data}/ground_truth.csv", title: corridor}

connections:
  - query.image -> dich.image
  - dich.pairing -> report.pairing
  - dich.shift -> report.shift
