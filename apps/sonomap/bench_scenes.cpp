#include "bench_scenes.hpp"

namespace sonomap::app {

map::VoxelMap furnishedRoom(double res) {
  map::MapOptions mo;
  mo.resolution_m = res;
  map::VoxelMap m(mo);
  const float occ = m.model().clamp_max, fr = m.model().clamp_min;
  const int nx = static_cast<int>(6.7 / res), ny = static_cast<int>(6.8 / res),
            nz = static_cast<int>(2.5 / res);
  struct Box {
    double x0, y0, z0, x1, y1, z1;
    std::uint8_t category;
  };
  const Box furniture[] = {
      {2.0, 2.5, 0.70, 3.6, 3.4, 0.75, 5},  {2.05, 2.55, 0.0, 2.1, 2.6, 0.70, 5},
      {3.5, 2.55, 0.0, 3.55, 2.6, 0.70, 5}, {2.05, 3.3, 0.0, 2.1, 3.35, 0.70, 5},
      {3.5, 3.3, 0.0, 3.55, 3.35, 0.70, 5}, {0.0, 5.9, 0.0, 1.0, 6.8, 2.0, 5},
      {1.1, 6.3, 0.0, 2.1, 6.8, 2.0, 5},    {4.5, 0.2, 0.0, 6.5, 1.1, 0.8, 7},
      {5.0, 6.6, 0.5, 6.2, 6.7, 1.2, 6},    {4.9, 6.3, 0.0, 6.3, 6.8, 0.5, 5},
      {2.5, 1.8, 0.0, 2.9, 2.2, 0.9, 7},    {2.5, 3.7, 0.0, 2.9, 4.1, 0.9, 7}};
  const auto inBox = [&](const Box& b, double x, double y, double z) {
    return x >= b.x0 && x < b.x1 && y >= b.y0 && y < b.y1 && z >= b.z0 && z < b.z1;
  };
  for (int z = -1; z <= nz; ++z)
    for (int y = -1; y <= ny; ++y)
      for (int x = -1; x <= nx; ++x) {
        const double cx = (x + 0.5) * res, cy = (y + 0.5) * res, cz = (z + 0.5) * res;
        const bool in_x = x >= 0 && x < nx, in_y = y >= 0 && y < ny, in_z = z >= 0 && z < nz;
        std::uint8_t category = kUnknownLabel;
        if (in_x && in_y && in_z) {
          for (const Box& b : furniture)
            if (inBox(b, cx, cy, cz)) category = b.category;
          if (category == kUnknownLabel) {
            m.setLogOdds({x, y, z}, fr);
            continue;
          }
        } else if (in_x && in_y) {
          category = z < 0 ? 1 : 2;
        } else if (x < 0 && cy > 2.0 && cy < 4.0 && cz > 0.9 && cz < 2.1) {
          category = 3;  // window
        } else if (y < 0 && cx > 1.0 && cx < 1.9 && cz < 2.1) {
          category = 4;  // door
        } else {
          category = 0;
        }
        m.setLogOdds({x, y, z}, occ);
        m.addObservation({x, y, z}, nullptr, category);
      }
  return m;
}

}  // namespace sonomap::app
