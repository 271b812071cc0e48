# A bag -> a record (teach or repeat: the same format), through librosbag (no roscore needed): the image topic
# (sensor_msgs/Image or CompressedImage), each image with the command (Twist on cmd_topic) and the odometry
# (odom_topic) in force when it was recorded. A topic the bag lacks is left out with a warning.
#   dichflow run graphs/tools/import_rosbag.yaml --set input=drive.bag --set output=records/route1
#   dichflow run graphs/tools/import_rosbag.yaml --set input=drive.bag --set output=records/route1 --set only_while_moving=true
# Paths given with --set are relative to the current directory.
dichflow: 1
name: import_rosbag
description: Reads a bag's image topic, with its commands and odometry time-aligned, into a record.
variables:
  input:                           # the .bag file (required)
  output:                          # record directory to create (required)
  image_topic: /camera/image_raw
  cmd_topic: /cmd_vel              # "" = none
  odom_topic: /odom                # "" = none
  only_while_moving: false         # true: keep only the frames recorded while commanded to move (as a teach run does)
  fps: 30                          # nominal rate stored in record.yaml
  overwrite: false
  storage: raw  # frames as raw (0.92 MB per 640x480 colour frame: 553 MB for 20 s at 30 fps) or zstd (x1.1-2.4 smaller for ~1 ms more CPU a frame; docs/record-format.md)
stages:
  bag:
    type: ros.bag_reader
    params: {path: "${input}", image_topic: "${image_topic}", command_topic: "${cmd_topic}", odometry_topic: "${odom_topic}"}
  record:
    type: record.writer
    params: {path: "${output}", fps: "${fps}", camera: "${image_topic}", overwrite: "${overwrite}", only_while_moving: "${only_while_moving}",
             metadata: "source=${input}", storage: "${storage}"}
connections:
  - bag.image -> record.image
  - bag.command -> record.command
  - bag.odometry -> record.odometry
