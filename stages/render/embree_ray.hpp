// Setting up an Embree ray, shared by the renderers of the endoscope view and of the overview.
#pragma once

#include <embree3/rtcore.h>

#include <limits>

namespace endoproto::render {

// One ray from (ox, oy, oz) along the unit (dx, dy, dz), from `tnear` on, with no hit yet.
inline void start_ray(RTCRayHit& rh, float ox, float oy, float oz, float dx, float dy, float dz,
                      float tnear = 0.0f) {
  rh.ray.org_x = ox;
  rh.ray.org_y = oy;
  rh.ray.org_z = oz;
  rh.ray.dir_x = dx;
  rh.ray.dir_y = dy;
  rh.ray.dir_z = dz;
  rh.ray.tnear = tnear;
  rh.ray.tfar = std::numeric_limits<float>::infinity();
  rh.ray.time = 0.0f;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

}  // namespace endoproto::render
