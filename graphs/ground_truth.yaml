# The ground-truth tool (thesis 4.2.3): match every tau-th teach frame to a repeat frame by hand.
#   dichflow run graphs/ground_truth.yaml --set teach=rec/teach --set repeat=rec/repeat --set output=gt.csv
# Keys (also listed in the window): UP/DOWN repeat frame, PGUP/PGDN +-10, LEFT/RIGHT slide (A/D x10), ENTER record,
# N/SPACE skip, Q/ESC quit. Needs a display (or: Xvfb :99 & DISPLAY=:99 ...). Scripted keys: --set keys=keys.txt
# Paths given with --set are relative to the current directory.
dichflow: 1
name: ground_truth
description: Interactive ground truth (teach frame, repeat frame, horizontal shift) for a pair of teach records.
variables:
  teach:              # teach record directory (required)
  repeat:             # repeat record directory (required)
  output:             # ground-truth CSV to write / append to (required)
  tau: 5
  step: 1             # slide step, px
  zoom: 1             # magnify small images (e.g. 4 for 160x120); shifts are still saved in camera px
  keys: ""            # scripted keys file (tests, demos); empty = keyboard
  window: auto
  snapshot: ""        # save the last view as an image
stages:
  tool:
    type: groundtruth.tool
    params:
      teach: "${teach}"
      repeat: "${repeat}"
      output: "${output}"
      tau: "${tau}"
      step: "${step}"
      zoom: "${zoom}"
      keys: "${keys}"
      window: "${window}"
      snapshot: "${snapshot}"
