# Indoor corridor, 2.5 m wide x 30 m long, 2.7 m high: like corridor 3D of the thesis' indoor experiments.
# x runs along the corridor (0 .. 30), y across it (-1.25 .. +1.25, +y = left when driving towards +x).
name: corridor
seed: 3
start: {x: 1.5, y: 0.0, theta_deg: 0}
light: {level: 1.0, direction: [0.25, 0.35, -1.0], ambient: 0.6, diffuse: 0.5}

textures:
  floor_tiles:    {type: tiles,   color: [172, 166, 150], color2: [95, 92, 85], rows: 2, cols: 2, tile: [1.2, 1.2], variation: 0.12}
  ceiling_panels: {type: ceiling, color: [225, 225, 218], color2: [150, 150, 145], rows: 4, cols: 4, tile: [2.4, 2.4]}
  plaster_cream:  {type: plaster, color: [214, 204, 176], tile: [3.0, 2.7], variation: 0.12}
  plaster_grey:   {type: plaster, color: [186, 190, 192], tile: [3.0, 2.7], variation: 0.14}
  plaster_blue:   {type: plaster, color: [150, 175, 200], tile: [3.0, 2.7], variation: 0.12}
  brick_red:      {type: brick,   color: [158, 78, 52], color2: [196, 190, 178], rows: 16, cols: 4, tile: [1.0, 1.0], variation: 0.18}
  wood_panels:    {type: wood,    color: [150, 105, 62], color2: [70, 45, 25], cols: 6, tile: [1.5, 1.5], variation: 0.15}
  end_wall:       {type: tiles,   color: [120, 150, 135], color2: [210, 210, 205], rows: 8, cols: 8, tile: [1.0, 1.0], variation: 0.2}
  door_wood:      {type: door,    color: [140, 92, 50],  color2: [80, 80, 85],  size: [128, 256]}
  door_grey:      {type: door,    color: [120, 130, 140], color2: [60, 60, 64], size: [128, 256], rows: 1}
  door_green:     {type: door,    color: [60, 120, 80],  color2: [200, 200, 200], size: [128, 256], rows: 1}
  window_a:       {type: window,  color: [205, 225, 245], color2: [235, 235, 230], rows: 2, cols: 3, size: [256, 128]}
  poster_a:       {type: poster,  color: [250, 235, 120], color2: [30, 30, 30],   size: [128, 256], text: "SEMINAR"}
  poster_b:       {type: poster,  color: [240, 240, 240], color2: [170, 20, 30],  size: [128, 256]}
  poster_c:       {type: poster,  color: [120, 180, 230], color2: [10, 20, 60],   size: [256, 256], text: "LAB 3D"}
  poster_d:       {type: poster,  color: [230, 150, 90],  color2: [40, 20, 10],   size: [128, 256]}
  sign_exit:      {type: poster,  color: [40, 160, 70],   color2: [250, 250, 250], size: [256, 64], text: "EXIT"}
  radiator:       {type: wood,    color: [225, 225, 225], color2: [140, 140, 140], cols: 16, tile: [1.2, 1.0], variation: 0.02}
  cabinet_red:    {type: crate,   color: [190, 30, 30],   color2: [60, 10, 10], cols: 2, tile: [0.4, 0.4]}
  person_a:       {type: person,  color: [40, 70, 150],   color2: [30, 30, 40], size: [64, 256]}

floor:   {texture: floor_tiles}
ceiling: {texture: ceiling_panels, height: 2.7}

walls:
  # left side (y = +1.25)
  - name: left_a
    points: [[0, 1.25], [12, 1.25]]
    height: 2.7
    texture: plaster_cream
    decals:
      - {type: door,   texture: door_wood, at: 1.5,  width: 0.9, height: 2.05}
      - {type: poster, texture: poster_a,  at: 3.6,  width: 0.6, bottom: 1.1, height: 0.85}
      - {type: door,   texture: door_grey, at: 5.5,  width: 0.9, height: 2.05}
      - {type: poster, texture: poster_b,  at: 7.8,  width: 0.5, bottom: 1.2, height: 0.75}
      - {type: poster, texture: poster_c,  at: 9.0,  width: 0.9, bottom: 1.0, height: 0.9}
      - {type: door,   texture: door_wood, at: 10.6, width: 0.9, height: 2.05}
  - name: left_b
    points: [[12, 1.25], [18, 1.25]]
    height: 2.7
    texture: brick_red
    decals:
      - {type: window, texture: window_a, at: 0.8, width: 1.8, bottom: 0.9, height: 1.3}
      - {type: window, texture: window_a, at: 3.4, width: 1.8, bottom: 0.9, height: 1.3}
  - name: left_c
    points: [[18, 1.25], [30, 1.25]]
    height: 2.7
    texture: plaster_blue
    decals:
      - {type: door,   texture: door_green, at: 1.0,  width: 0.9, height: 2.05}
      - {type: poster, texture: poster_d,   at: 3.2,  width: 0.6, bottom: 1.1, height: 0.9}
      - {type: door,   texture: door_wood,  at: 5.0,  width: 0.9, height: 2.05}
      - {type: poster, texture: poster_a,   at: 7.4,  width: 0.6, bottom: 1.2, height: 0.85}
      - {type: door,   texture: door_grey,  at: 9.5,  width: 0.9, height: 2.05}
  # right side (y = -1.25)
  - name: right_a
    points: [[0, -1.25], [10, -1.25]]
    height: 2.7
    texture: plaster_grey
    decals:
      - {type: window, texture: window_a, at: 1.0, width: 1.8, bottom: 0.9, height: 1.3}
      - {type: window, texture: window_a, at: 4.2, width: 1.8, bottom: 0.9, height: 1.3}
      - {type: window, texture: window_a, at: 7.4, width: 1.8, bottom: 0.9, height: 1.3}
  - name: right_b
    points: [[10, -1.25], [20, -1.25]]
    height: 2.7
    texture: wood_panels
    decals:
      - {type: door,   texture: door_grey, at: 1.2, width: 0.9, height: 2.05}
      - {type: poster, texture: poster_c,  at: 3.0, width: 0.9, bottom: 1.0, height: 0.9}
      - {type: poster, texture: poster_b,  at: 4.6, width: 0.5, bottom: 1.2, height: 0.75}
      - {type: door,   texture: door_wood, at: 6.5, width: 0.9, height: 2.05}
      - {type: poster, texture: poster_d,  at: 8.4, width: 0.6, bottom: 1.1, height: 0.9}
  - name: right_c
    points: [[20, -1.25], [30, -1.25]]
    height: 2.7
    texture: plaster_cream
    decals:
      - {type: door,   texture: door_green, at: 0.8, width: 0.9, height: 2.05}
      - {type: window, texture: window_a,   at: 3.0, width: 1.8, bottom: 0.9, height: 1.3}
      - {type: poster, texture: poster_a,   at: 6.0, width: 0.6, bottom: 1.1, height: 0.85}
      - {type: door,   texture: door_wood,  at: 8.0, width: 0.9, height: 2.05}
  # ends
  - name: end_far
    points: [[30, -1.25], [30, 1.25]]
    height: 2.7
    texture: end_wall
    decals:
      - {type: door, texture: door_green, at: 0.8, width: 0.9, height: 2.05}
      - {type: sign, texture: sign_exit,  at: 0.85, width: 0.8, bottom: 2.15, height: 0.2}
  - name: end_near
    points: [[0, 1.25], [0, -1.25]]
    height: 2.7
    texture: end_wall

boxes:
  # radiators under the right-side windows, a fire cabinet, a bench
  - {center: [1.9, -1.2], size: [1.2, 0.08], height: 0.55, base: 0.15, texture: radiator}
  - {center: [5.1, -1.2], size: [1.2, 0.08], height: 0.55, base: 0.15, texture: radiator}
  - {center: [8.3, -1.2], size: [1.2, 0.08], height: 0.55, base: 0.15, texture: radiator}
  - {center: [14.2, 1.2], size: [0.35, 0.1], height: 0.7, base: 0.9, texture: cabinet_red}
  - {center: [24.5, 1.05], size: [1.6, 0.4], height: 0.85, texture: wood_panels}

pedestrians:
  - {path: [[26, 0.45], [6, 0.45]], speed: 1.1, texture: person_a, start: 0}
