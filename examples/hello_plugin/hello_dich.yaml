# DICH perception on a folder of images (teach and repeat the same: make_frames.yaml writes one), its difference
# images counted by a stage of this out-of-tree plugin. dich/perception.yaml is not beside this file: it is one of
# the graphs shipped with dichflow (<prefix>/share/dichflow/graphs), which include: looks in.
dichflow: 1
name: hello-dich
variables:
  frames:           # folder of images (make_frames.yaml)
  tau: 5
  width: 64
  height: 48
resources:
  teach_memory: {type: dich.teach_memory, params: {record: "${frames}", tau: "${tau}", width: "${width}", height: "${height}"}}
include:
  - {file: dich/perception.yaml, as: dich, with: {tau: "${tau}", width: "${width}", height: "${height}"}}
stages:
  camera: {type: io.images, params: {path: "${frames}"}}
  count: {type: hello_dich.differences, params: {min: 3}}
connections:
  - camera.image -> dich.image
  - dich.difference -> count.difference
