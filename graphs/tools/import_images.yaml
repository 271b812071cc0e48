# Folder (or glob) of images -> teach record, in natural order (img2 before img10); stamps = index / fps.
#   dichflow run graphs/tools/import_images.yaml --set input=/data/corridor/ref --set output=records/ref
#   dichflow run graphs/tools/import_images.yaml --set 'input=/data/run/*.png' --set output=records/run --set fps=10
# Paths given with --set are relative to the current directory.
dichflow: 1
name: import_images
description: Reads a directory or glob of image files into a teach record.
variables:
  input:               # directory or glob pattern (required)
  output:              # record directory to create (required)
  fps: 30              # frame rate the stamps assume, also stored in record.yaml
  camera: imported images
  overwrite: false
  storage: raw  # frames as raw (0.92 MB per 640x480 colour frame: 553 MB for 20 s at 30 fps) or zstd (x1.1-2.4 smaller for ~1 ms more CPU a frame; docs/record-format.md)
stages:
  images:
    type: io.images
    params: {path: "${input}", fps: "${fps}"}
  record:
    type: record.writer
    params: {path: "${output}", fps: "${fps}", camera: "${camera}", overwrite: "${overwrite}", metadata: "source=${input}", storage: "${storage}"}
connections:
  - images.image -> record.image
