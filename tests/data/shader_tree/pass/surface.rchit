#version 460
#extension GL_EXT_ray_tracing : require
layout(location = 0) rayPayloadInEXT vec3 radiance;
hitAttributeEXT vec2 attributes;
void main() { radiance = vec3(attributes, 1.0 - attributes.x - attributes.y); }
