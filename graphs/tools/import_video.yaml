# Video file -> teach record (frames numbered from 0 as in the file, stamps = position in the video).
#   dichflow run graphs/tools/import_video.yaml --set input=clip.mp4 --set output=records/clip
# Paths given with --set are relative to the current directory.
dichflow: 1
name: import_video
description: Decodes a video file (anything OpenCV's FFmpeg back end reads) into a teach record.
variables:
  input:               # video file (required)
  output:              # record directory to create (required)
  fps: 0               # nominal rate stored in record.yaml; 0 = unknown (stamps come from the video either way)
  camera: imported video
  overwrite: false
  storage: raw  # frames as raw (0.92 MB per 640x480 colour frame: 553 MB for 20 s at 30 fps) or zstd (x1.1-2.4 smaller for ~1 ms more CPU a frame; docs/record-format.md)
stages:
  video:                 # record.reader decodes a video as the offline repeat and the teach memory read it (video.hpp),
    type: record.reader  # so an imported record holds the very frames those see when given the video itself
    params: {path: "${input}"}
  record:
    type: record.writer
    params: {path: "${output}", fps: "${fps}", camera: "${camera}", overwrite: "${overwrite}", metadata: "source=${input}", storage: "${storage}"}
connections:
  - video.image -> record.image
