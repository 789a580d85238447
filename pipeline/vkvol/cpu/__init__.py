"""fp64 ports of the shaders, for references and oracles: each function mirrors one GLSL
function (or the runner's host maths) and names it.

- `camera`: the pinhole ray of every pixel (camera.glsl, runner/src/camera.cpp)
- `slab`: the ray / box slab test (ray_box.glsl)
- `noise`: Perlin's Improved Noise and turbulence (noise.glsl)
- `filters`: the GPU's linear texture filtering and ramp look-ups
- `volumes`: the volume functions (volumes/*.glsl)
- `integrator`: the front-to-back march, converged by step doubling (march.glsl, integrate.glsl)
- `closed_form`: exact images of the homogeneous box and the analytic media
- `assets`, `reference`: what a scene's reference reads, and the reference image of a scene
"""
