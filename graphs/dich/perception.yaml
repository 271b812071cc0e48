# DICH perception, shared by every repeat graph (offline, online, simulated): camera frames in, localization
# estimates out. The teach memory is a resource of the including graph, named by the `memory` variable.
# Difference parameters must be the same here and in that resource: both take them from the same variables.
dichflow: 1
description: camera frames -> difference images -> aROIs -> pairing -> shift -> localization estimate

variables:
  memory: teach_memory      # name of the dich.teach_memory resource declared by the including graph
  delta: 0.1                # Table 5.1
  tau: 5
  width: 256
  height: 192
  alpha: 12
  beta: 12
  w_r: 20
  w_t: 50
  lambda: 0.98
  w_c: 16
  initial: start_of_route   # or global_search (kidnapped robot)

stages:
  difference:
    type: dich.difference_image
    params: {delta: "${delta}", tau: "${tau}", width: "${width}", height: "${height}"}
  arois:
    type: dich.arois
    params: {alpha: "${alpha}"}
  pairing:
    type: dich.pairing
    params: {memory: "${memory}", beta: "${beta}", w_r: "${w_r}", w_t: "${w_t}", lambda: "${lambda}", initial: "${initial}"}
  shift:
    type: dich.shift
    params: {memory: "${memory}", w_c: "${w_c}", w_r: "${w_r}"}

connections:
  - difference.difference -> arois.difference
  - arois.arois -> pairing.arois
  - pairing.pairing -> shift.pairing

inputs:
  image: difference.image
outputs:
  difference: difference.difference
  pairing: pairing.pairing
  shift: shift.shift
  estimate: shift.estimate
