# The camera flies a path through four poses, resting at the third before it rises over the fleet.
# Every other key as in cappadocia.yaml; `cappa schema` lists them all with their defaults.
name: keyframes
seed: 7
output:
  width: 1280
  height: 720
  fps: 30
  frames: 300
  samples: 1      # MSAA; 4 is crisper and about twice as slow on a CPU
  fxaa: true
framing:
  fov: 42
  pitch: -9
  azimuth: 22
terrain:
  heightmap: heightmap.png
  textures: [terrain_low.png, terrain_high.png]
  size: 170
  texture_repeat: 14
  y_offset: 0.2
  limits: {low: 0.13, high: 0.24}
  noise: {amplitude: 0.06, frequency: 5}
sun:
  color: [1.0, 0.58, 0.28]
  intensity: 2.4
  azimuth: 0
  elevation: 4.5
  distance: 420
  radius: 13
  disc_brightness: 2.4
sky:
  haze: 0.0020
  ambient_intensity: 0.55
balloons:
  count: 9
  height: [20, 36]
  radius: [6, 34]
  # Each burner a random hue (`colors: [[1, 0.55, 0.18], ...]` for a palette instead), lighting
  # its neighbours and the ground below as far as the picture can show (no `range`).
  light: {intensity: [1.5, 4.0], falloff: 6}
  waypoints: {every: 4, points: 6, speed: [1.5, 3.0]}
  physics:
    count: 1
    burner:
      - {at: 1.0, duration: 2.0, strength: 1.5}
      - {at: 5.0, duration: 2.5, strength: 1.5}
      - {at: 9.0, duration: 3.0, strength: 1.2}

camera:
  keyframes:
    - {time: 0, position: [-70, 30, -90], target: [0, 25, 0], fov: 42}
    - {time: 3, position: [-30, 22, -70], target: [0, 28, 0], fov: 45}
    - {time: 6, position: [20, 25, -65], target: [0, 28, 5], fov: 45, easing: ease-in-out}
    - {time: 10, position: [45, 60, -40], target: [0, 20, 10], fov: 50}
