// The pinhole camera of the scene conventions: pixel (i, j) is sampled through its centre, and
// row j = 0 is the top row of the image.
#ifndef VKVOL_CAMERA_GLSL
#define VKVOL_CAMERA_GLSL

struct Ray {
  vec3 origin;
  vec3 dir;  // unit length
};

Ray vkvol_camera_ray(FrameUniform camera, uvec2 pixel, uvec2 size) {
  vec2 uv = (vec2(pixel) + 0.5) / vec2(size);
  vec3 dir = camera.forward.xyz + (2.0 * uv.x - 1.0) * camera.right.xyz +
             (1.0 - 2.0 * uv.y) * camera.up.xyz;
  return Ray(camera.eye.xyz, normalize(dir));
}

#endif  // VKVOL_CAMERA_GLSL
