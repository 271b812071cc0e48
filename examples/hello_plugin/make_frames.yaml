# Test images for hello_dich.yaml: 40 noise frames of 128x96, written as PNG files into `directory`.
dichflow: 1
name: hello-make-frames
variables:
  directory:        # the folder to write (created when missing)
stages:
  pattern: {type: io.test_pattern, params: {count: 40, width: 128, height: 96, channels: 1, pattern: noise}}
  files: {type: io.image_writer, params: {directory: "${directory}"}}
connections:
  - pattern.image -> files.image
