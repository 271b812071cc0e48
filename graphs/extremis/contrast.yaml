# Extremis experiment, contrast (thesis 5.3.1, Eq. 5.1): the repeat record's contrast reduced by c,
# I' = I - c (I - mean I), then offline DICH against the unchanged teach record.
#   build/bin/dichflow-sweep graphs/extremis/contrast.yaml --vary c=0,0.2,0.4,0.6,0.8,0.9 \
#       --plot pairing_mae --plot shift_mae -o out/extremis/contrast --set teach=... --set repeat=... --set ground_truth=...
dichflow: 1
name: extremis-contrast
variables:
  teach: ${cwd}/records/teach
  repeat: ${cwd}/records/repeat
  ground_truth: ""
  output: ${cwd}/out/extremis/contrast
  c: 0.5
  tau: 5
  width: 256
  height: 192
  alpha: 12
  beta: 12
  w_r: 20
  w_t: 50
  lambda: 0.98
  w_c: 16
  max_arois: 30
  aroi_cutoff: 0.02
  normalise_rows: false
  slope_min: 0.25
  slope_max: 3
  contrast_match: false   # the repeat's contrast match (on in every other repeat graph) undoes Eq. 5.1: off, so the sweep measures the method itself (thesis 5.3.1); true shows it restored
settings:
  max_frames_in_flight: 8
resources:
  teach_memory:
    type: dich.teach_memory
    params: {record: "${teach}", tau: "${tau}", width: "${width}", height: "${height}", fps: 1}
include:
  - file: ../dich/perception.yaml
    as: dich
    with: {tau: "${tau}", width: "${width}", height: "${height}", alpha: "${alpha}", beta: "${beta}", w_r: "${w_r}", w_t: "${w_t}",
           lambda: "${lambda}", w_c: "${w_c}", max_arois: "${max_arois}", aroi_cutoff: "${aroi_cutoff}",
           normalise_rows: "${normalise_rows}", slope_min: "${slope_min}", slope_max: "${slope_max}", contrast_match: "${contrast_match}"}
stages:
  repeat:
    type: record.reader          # image folders: import them first (graphs/tools/import_images.yaml)
    params: {path: "${repeat}"}
  contrast:
    type: extremis.contrast
    params: {c: "${c}", mode: luminance}
  report:
    type: dich.report
    params: {memory: teach_memory, output: "${output}", ground_truth: "${ground_truth}", plots: false}
connections:
  - repeat.image -> contrast.image
  - contrast.image -> dich.image
  - dich.pairing -> report.pairing
  - dich.shift -> report.shift
