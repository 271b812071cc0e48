# Offline repeat (thesis 4.2.2, Fig 4.4): a teach record and a repeat record (either may be a video file instead:
# no import needed; a video teach's cache goes to ~/.cache/dichflow/dich unless teach_cache_dir says) -> estimates CSV, similarity and
# shift maps in the thesis layout, and, with ground truth (graphs/ground_truth.yaml), the pairing and shift
# errors. Streams the repeat record; runs as fast as the CPU allows.
#
#   build/bin/dichflow run graphs/repeat_offline.yaml --set teach=records/a --set repeat=records/b \
#       --set ground_truth=records/b-gt.csv --set output=out/a-vs-b
dichflow: 1
name: repeat-offline
description: teach record + repeat record -> estimates.csv, similarity_map.png, shift_map.png, summary.yaml
variables:
  teach: ${cwd}/records/teach
  repeat: ${cwd}/records/repeat
  output: ${cwd}/out/repeat-offline
  ground_truth: ""               # CSV from graphs/ground_truth.yaml (or ranges / simulator truth); "" = none
  initial: start_of_route
  preset: default               # or thesis: Table 5.1 behaviour (lambda trend, Eq. 3.16) to compare (docs/dich.md)
  pace: max                      # or recorded: replay at the recorded rate
  teach_cache_dir: ""            # where the teach difference images are cached; "" = the user cache folder (~/.cache/dichflow/dich)
  # DICH parameters worth sweeping (dichflow-sweep --vary w_r=10,20,40); defaults: thesis Table 5.1.
  # Any other stage parameter: --set dich/pairing.NAME=VALUE (dichflow inspect dich.pairing lists them).
  delta: 0.1                     # Eq. 3.2 change threshold on the log luminance ratio (teach memory and repeat alike)
  tau: 5                         # Eq. 3.3 camera frames per difference image (teach memory and repeat alike)
  contrast_sd: 0                 # stretch frames of lower luminance sd to this before differencing (a dim or hazy repeat; 0 = off; docs/accuracy.md)
  contrast_match: true           # stretch the repeat's frames to the teach's contrast only while clearly lower (below 0.5 x the teach's luminance sd / mean)
  alpha: 12                      # Eq. 3.4 aROI padding (px)
  beta: 12                       # Eq. 3.6 neighbourhood search padding (px)
  w_r: 20                        # Eq. 3.9 repeat images in the similarity map
  w_t: 50                        # Eq. 3.10 teach images in the similarity map
  lambda: 0.98                   # Eq. 3.12-3.13 trend update rate (used by preset: thesis, whose trend is the lambda blend)
  w_c: 16                        # Eq. 3.15 teach column width (px)
  teach_cache: 54                # teach images kept prepared (0.5 MB each): w_t + 4 is enough, 14 MB less than the default; raise it with w_t
settings:
  max_frames_in_flight: 8        # bounds memory: 8 camera frames in flight are plenty to keep both cores busy
resources:
  teach_memory:
    type: dich.teach_memory
    params: {record: "${teach}", cache_dir: "${teach_cache_dir}", delta: "${delta}", tau: "${tau}", contrast_sd: "${contrast_sd}"}
include:
  - file: dich/perception.yaml
    as: dich
    with: {initial: "${initial}", preset: "${preset}", delta: "${delta}", tau: "${tau}", contrast_sd: "${contrast_sd}", contrast_match: "${contrast_match}", alpha: "${alpha}", beta: "${beta}",
           w_r: "${w_r}", w_t: "${w_t}", lambda: "${lambda}", w_c: "${w_c}", teach_cache: "${teach_cache}"}
stages:
  repeat:
    type: record.reader
    pace: "${pace}"
    params: {path: "${repeat}", luminance: true}   # DICH needs only the luminance: a video is decoded straight to it
  report:
    type: dich.report
    params: {memory: teach_memory, output: "${output}", ground_truth: "${ground_truth}", title: repeat-offline}
connections:
  - repeat.image -> dich.image
  - dich.pairing -> report.pairing
  - dich.shift -> report.shift
