# DICH perception, shared by every repeat graph (offline, online, simulated): camera frames in, localization
# estimates out. The teach memory is a resource of the including graph, named by the `memory` variable.
# Difference parameters must be the same here and in that resource: both take them from the same variables.
dichflow: 1
description: camera frames -> difference images -> aROIs -> pairing -> shift -> localization estimate

variables:
  memory: teach_memory      # name of the dich.teach_memory resource declared by the including graph
  delta: 0.1                # Table 5.1
  tau: 5
  contrast_sd: 0            # stretch low-contrast frames to this luminance sd before differencing (0 = off, thesis)
  contrast_match: true      # stretch the repeat's frames to the teach's contrast while clearly lower (below 0.5 x; thesis preset: off)
  width: 256
  height: 192
  alpha: 12
  beta: 12
  w_r: 20
  w_t: 50
  lambda: 0.98
  w_c: 16
  initial: start_of_route   # or global_search (kidnapped robot)
  max_arois: 30             # aROI cap (0 = all, thesis) and cutoff fraction of the maximum saliency
  aroi_cutoff: 0.02
  normalise_rows: false
  slope_min: 0.25           # a moving robot progresses along the route (standing J's are held, not fitted)
  slope_max: 3
  global_exhaustive_below: 0
  min_columns: 3            # repeat images before the first trend fit (2016 code: 5)
  rate_noise: 0.2           # how much the speed along the route may change per image (teach images per repeat image)
  switch_after: 3           # rejected fits in a row, agreeing with each other, before the trend is replaced by them
  global_min_confidence: 0.5
  teach_cache: 0            # teach images kept prepared (~1 MB each); 0 = w_t + 32
  shift_w_r: "${w_r}"       # Eq. 3.16 pairs summed by the shift; Table 5.1: the same w_r as the pairing
  preset: default           # or thesis: the thesis' trend (lambda blend), global search and Eq. 3.16 (docs/dich.md)

stages:
  difference:
    type: dich.difference_image
    # memory: its difference parameters are checked to agree, and its contrast is the contrast match's reference
    params: {delta: "${delta}", tau: "${tau}", contrast_sd: "${contrast_sd}", width: "${width}", height: "${height}", memory: "${memory}",
             contrast_match: "${contrast_match}", preset: "${preset}"}
  arois:
    type: dich.arois
    params: {alpha: "${alpha}", max_count: "${max_arois}", cutoff: "${aroi_cutoff}"}
  pairing:
    type: dich.pairing
    params: {memory: "${memory}", beta: "${beta}", w_r: "${w_r}", w_t: "${w_t}", lambda: "${lambda}", initial: "${initial}",
             normalise_rows: "${normalise_rows}", slope_min: "${slope_min}", slope_max: "${slope_max}",
             global_exhaustive_below: "${global_exhaustive_below}", global_min_confidence: "${global_min_confidence}",
             teach_cache: "${teach_cache}", preset: "${preset}", min_columns: "${min_columns}", rate_noise: "${rate_noise}",
             switch_after: "${switch_after}"}
  shift:
    type: dich.shift
    params: {memory: "${memory}", w_c: "${w_c}", w_r: "${shift_w_r}", preset: "${preset}"}

connections:
  - difference.difference -> arois.difference
  - arois.arois -> pairing.arois
  - pairing.pairing -> shift.pairing

inputs:
  image: difference.image
  odometry: pairing.odometry   # optional: the repeat robot's odometry, evidence of the trend's rate (online graphs)
outputs:
  difference: difference.difference
  pairing: pairing.pairing
  shift: shift.shift
  estimate: shift.estimate
