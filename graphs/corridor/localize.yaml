# DICH on the real "Corridor" data (two traversals, 160x120 fisheye JPEGs; see ../shared/data/corridor):
# ref = teach, query = repeat, scored against the ground-truth ranges. The parameters are the corridor preset of
# plugins/dich (dich/presets.hpp, README "Corridor"): Table 5.1 except
#   tau 1       frames are far apart (a slow camera): one difference image per consecutive pair = one place;
#   beta 30     the runs differ by a lateral offset seen through a fisheye: matches lie up to ~30 J px away;
#   all aROIs   (cap and cutoff off, as in the thesis): the evidence per aROI is weak here;
#   normalise_rows, slopes 0.75..1.33, exhaustive global search below 200 images, min confidence 0.5.
#   build/bin/dichflow run graphs/corridor/localize.yaml            (start of route)
#   build/bin/dichflow run graphs/corridor/localize.yaml --set initial=global_search
dichflow: 1
name: corridor-localize
variables:
  data: ../../../shared/data/corridor
  output: ${cwd}/out/corridor  # outputs go under the current directory, never into the checkout or the data
  initial: start_of_route

resources:
  teach_memory:
    type: dich.teach_memory
    params: {record: "${data}/ref", fps: 1, tau: 1}

include:
  - file: ../dich/perception.yaml
    as: dich
    with: {tau: 1, beta: 30, max_arois: 0, aroi_cutoff: 0, normalise_rows: true, slope_min: 0.75, slope_max: 1.33, min_columns: 5, rate_noise: 0.005, switch_after: 5,
           global_exhaustive_below: 200, global_min_confidence: 0.5, initial: "${initial}"}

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
