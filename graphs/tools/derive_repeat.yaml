# One real drive (a record or a video) -> a teach record, a repeat record and the repeat's exact ground truth
# (docs/accuracy.md): the teach is every base_step-th source frame through a centred crop window; the repeat
# follows a speed profile, its window slides sideways by a known shift, then brightness, contrast (Eq. 5.1)
# and occlusion are applied. The truth CSV is in the ground-truth tool's format, which dich.report reads.
#   dichflow run graphs/tools/derive_repeat.yaml --set source=../shared/data/dashcam/solidWhiteRight.mp4 \
#       --set output=out/derived/2x --set speed=2
#   ... --set speed=1:40,0:50,cycle    (stop-and-go)   --set weave_amplitude=14 --set weave_period=100 (weaving)
# Writes OUTPUT/teach, OUTPUT/repeat (records) and OUTPUT/gt.csv. Paths given with --set: relative to the
# current directory.
dichflow: 1
name: derive_repeat
description: A derived teach/repeat pair with exact ground truth (speed, sideways drift, brightness, contrast, occlusion, start).
variables:
  source:               # record directory or video file (required)
  output:               # directory for teach/, repeat/ and gt.csv (required)
  base_step: 2          # source frames per teach frame (speed 1 = this many source frames per repeat frame)
  crop: 0.75            # window width / source width: the rest is room for the sideways drift
  downscale: 1          # integer area downscale of the window
  speed: "1"            # speed profile (extremis.derive): 2 | 0.5..2:60,2 | 1:40,0:50,cycle
  start: 0              # teach frame where the repeat starts
  shift: 0              # constant sideways shift, camera px (+ = repeat content to the right)
  weave_amplitude: 0    # sinusoidal shift amplitude, camera px
  weave_period: 200     # repeat frames per weaving cycle
  noise: 1.0            # repeat sensor noise, grey levels (a standing camera is never bit-identical)
  seed: 1
  gain: 1.0             # brightness: I' = gain I + offset
  offset: 0
  c: 0                  # contrast reduction, Eq. 5.1 (luminance)
  w: 0                  # occlusion band width, fraction of the image width (static noise)
  fps: 30
  overwrite: true
  storage: raw  # frames as raw (0.92 MB per 640x480 colour frame: 553 MB for 20 s at 30 fps) or zstd (x1.1-2.4 smaller for ~1 ms more CPU a frame; docs/record-format.md)
settings:
  max_frames_in_flight: 8
stages:
  teach:
    type: extremis.derive
    params: {source: "${source}", role: teach, base_step: "${base_step}", crop: "${crop}", downscale: "${downscale}", fps: "${fps}"}
  teach_record:
    type: record.writer
    params: {path: "${output}/teach", fps: "${fps}", camera: "derived teach", overwrite: "${overwrite}",
             metadata: "source=${source};base_step=${base_step};crop=${crop};downscale=${downscale}", storage: "${storage}"}
  repeat:
    type: extremis.derive
    params: {source: "${source}", role: repeat, base_step: "${base_step}", crop: "${crop}", downscale: "${downscale}",
             speed: "${speed}", start: "${start}", shift: "${shift}", weave_amplitude: "${weave_amplitude}",
             weave_period: "${weave_period}", noise: "${noise}", seed: "${seed}", ground_truth: "${output}/gt.csv", fps: "${fps}"}
  brightness:
    type: extremis.brightness
    params: {gain: "${gain}", offset: "${offset}"}
  contrast:
    type: extremis.contrast
    params: {c: "${c}"}                # per channel: grey and colour sources alike
  occlusion:
    type: extremis.occlusion
    params: {w: "${w}", seed: "${seed}", mode: static}
  repeat_record:
    type: record.writer
    params: {path: "${output}/repeat", fps: "${fps}", camera: "derived repeat", overwrite: "${overwrite}",
             metadata: "source=${source};speed=${speed};start=${start};shift=${shift};weave_amplitude=${weave_amplitude};weave_period=${weave_period};noise=${noise};gain=${gain};offset=${offset};c=${c};w=${w}", storage: "${storage}"}
connections:
  - teach.image -> teach_record.image
  - repeat.image -> brightness.image
  - brightness.image -> contrast.image
  - contrast.image -> occlusion.image
  - occlusion.image -> repeat_record.image
