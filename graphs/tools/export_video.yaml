# Teach record -> video file for viewing (lossy with MJPG; use fourcc FFV1 and a .mkv output for lossless).
#   dichflow run graphs/tools/export_video.yaml --set input=records/ref --set output=ref.avi
# Paths given with --set are relative to the current directory.
dichflow: 1
name: export_video
description: Writes a teach record's frames to a video file.
variables:
  input:               # record directory (required)
  output:              # video file, e.g. out.avi (required)
  fourcc: MJPG
  fps: 30
stages:
  record:
    type: record.reader
    params: {path: "${input}"}
  video:
    type: io.video_writer
    params: {path: "${output}", fourcc: "${fourcc}", fps: "${fps}"}
connections:
  - record.image -> video.image
