# Outdoor-like open area: a parking lot with building facades, pillars, boxes and trees, in the spirit of
# the thesis' outdoor experiments behind building 3D. x east (0 .. 40), y north (0 .. 30); no ceiling.
name: open_area
seed: 11
start: {x: 4.0, y: 8.0, theta_deg: 0}
light: {level: 1.0, direction: [0.45, -0.35, -0.6], ambient: 0.45, diffuse: 0.7}
sky: {zenith: [95, 140, 210], horizon: [205, 220, 235]}

textures:
  asphalt:      {type: asphalt, color: [105, 105, 108], color2: [235, 235, 225], cols: 1, tile: [2.5, 5.0], size: [256, 512], variation: 0.25}
  facade_brick: {type: brick,   color: [150, 85, 60], color2: [185, 180, 170], rows: 32, cols: 8, tile: [3.0, 3.0], size: [512, 512]}
  facade_a:     {type: facade,  color: [210, 200, 180], color2: [50, 65, 80], rows: 3, cols: 2, tile: [6.0, 9.0], size: [256, 512]}
  facade_b:     {type: facade,  color: [175, 180, 185], color2: [40, 50, 70], rows: 2, cols: 3, tile: [6.0, 6.0]}
  concrete:     {type: plaster, color: [165, 162, 155], tile: [1.5, 1.5], variation: 0.2}
  crate:        {type: crate,   color: [170, 120, 70], color2: [70, 45, 25], cols: 4, tile: [1.2, 1.2]}
  container:    {type: wood,    color: [40, 90, 150], color2: [20, 40, 70], cols: 12, tile: [2.4, 2.6], variation: 0.08}
  bark:         {type: bark,    color: [95, 70, 50], color2: [45, 32, 22], size: [64, 256], tile: [0.6, 1.5]}
  leaves:       {type: foliage, color: [70, 130, 50], color2: [30, 70, 25], tile: [2.0, 2.0]}
  hedge:        {type: foliage, color: [60, 110, 45], color2: [25, 55, 20], tile: [1.5, 1.5]}
  door_glass:   {type: door,    color: [90, 90, 95], color2: [40, 40, 45], size: [128, 256], rows: 1}
  poster_park:  {type: poster,  color: [30, 80, 160], color2: [250, 250, 250], size: [256, 256], text: "P"}
  poster_bikes: {type: poster,  color: [240, 240, 235], color2: [20, 20, 20], size: [128, 256], text: "BIKES"}
  person_b:     {type: person,  color: [180, 40, 40], color2: [40, 40, 90], size: [64, 256]}
  person_c:     {type: person,  color: [230, 200, 60], color2: [60, 50, 40], size: [64, 256]}

floor: {texture: asphalt}

walls:
  - name: north_building
    points: [[-5, 22], [45, 22]]
    height: 9.0
    texture: facade_a
    decals:
      - {type: door,   texture: door_glass,   at: 13.0, width: 1.6, height: 2.4}
      - {type: door,   texture: door_glass,   at: 31.0, width: 1.6, height: 2.4}
      - {type: poster, texture: poster_park,  at: 20.0, width: 1.2, bottom: 1.0, height: 1.2}
  - name: east_building
    points: [[45, 22], [45, -10]]
    height: 6.0
    texture: facade_b
  - name: west_wall
    points: [[-5, -10], [-5, 22]]
    height: 4.0
    texture: facade_brick
    decals:
      - {type: poster, texture: poster_bikes, at: 18.0, width: 0.8, bottom: 1.0, height: 1.4}
  - name: south_hedge
    points: [[45, -10], [-5, -10]]
    height: 2.2
    texture: hedge

boxes:
  - {center: [12, 14], size: [6.0, 2.4], height: 2.6, texture: container}
  - {center: [26, 4], size: [1.2, 1.2], height: 1.2, texture: crate}
  - {center: [27.5, 4.4], size: [1.2, 1.2], yaw_deg: 20, height: 1.2, texture: crate}
  - {center: [33, 15], size: [4.0, 4.0], yaw_deg: 10, height: 3.5, texture: facade_brick}
  - {center: [8, 0], size: [3.0, 0.5], height: 1.1, texture: concrete}

cylinders:
  - {center: [16, 7], radius: 0.3, height: 4.0, texture: concrete}
  - {center: [22, 7], radius: 0.3, height: 4.0, texture: concrete}
  - {center: [28, 7], radius: 0.3, height: 4.0, texture: concrete}
  - {center: [36, 3], radius: 0.25, height: 3.0, texture: concrete}

trees:
  - {at: [18, 17], trunk_texture: bark, crown_texture: leaves}
  - {at: [24, 18], crown_radius: 1.6, crown_height: 3.0, trunk_texture: bark, crown_texture: leaves}
  - {at: [40, 10], crown_radius: 1.4, trunk_texture: bark, crown_texture: leaves}
  - {at: [2, -4], crown_radius: 1.8, crown_height: 3.5, trunk_texture: bark, crown_texture: leaves}
  - {at: [30, -5], trunk_texture: bark, crown_texture: leaves}

pedestrians:
  - {path: [[30, 12], [10, 12], [10, 3]], speed: 1.3, texture: person_b}
  - {path: [[38, -2], [38, 18]], speed: 0.9, texture: person_c, start: 5.0}
