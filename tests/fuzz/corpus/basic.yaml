dichflow: 1
variables: {x: 1, n: {default: 3}}
resources:
  r: {type: f.res, params: {flag: true}}
stages:
  s: {type: f.src, params: {count: "${n}", mode: b}, pace: recorded}
  m: {type: f.mid, params: {gain: 0.5, mem: r, file: "${env:HOME:-/tmp}/x"}}
  k: {type: f.sink}
connections:
  - s.out -> m.a
  - {from: m.out, to: m.b, back_edge: true}
  - {from: m.out, to: k.in, queue: latest, capacity: 2}
settings: {max_frames_in_flight: 2, drain_timeout: 1.5}
