// The room envelope of incomplete scans: shoeboxes and an L-shaped room with holes in floor,
// ceiling and walls, against the same rooms scanned complete (which the envelope must rebuild
// exactly) and their closed forms.

#include <cmath>
#include <functional>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "sonomap/acoustics/room_acoustics.hpp"
#include "sonomap/acoustics/room_envelope.hpp"
#include "synthetic_rooms.hpp"

namespace sonomap::acoustics {
namespace {

const MaterialDatabase& db() {
  static const auto d = MaterialDatabase::loadDefault();
  return *d;
}

/// A room of free interior columns interior(x, y) over z in [0, nz), with a one-voxel shell: floor
/// at z = -1 and ceiling at z = nz over the interior and wall columns, walls in the columns
/// 8-adjacent to the interior. category(x, y, z) gives each shell voxel its category; cells with
/// unseen(x, y, z) stay unknown (the holes of a scan).
struct RoomSpec {
  int nx = 79, ny = 99, nz = 59;  // a 4 x 5 x 3 m shoebox at 5 cm (through the shell centres)
  std::function<bool(int, int)> interior;               ///< empty: [0, nx) x [0, ny)
  std::function<std::uint8_t(int, int, int)> category;  ///< empty: floor, ceiling, wall
  std::function<bool(int, int, int)> unseen;            ///< empty: none
};

map::VoxelMap makeRoom(const RoomSpec& s) {
  map::MapOptions o;
  o.resolution_m = 0.05;
  map::VoxelMap m(o);
  const auto interior = [&](int x, int y) {
    if (s.interior) return s.interior(x, y);
    return x >= 0 && y >= 0 && x < s.nx && y < s.ny;
  };
  const auto category = [&](int x, int y, int z) {
    if (s.category) return s.category(x, y, z);
    return static_cast<std::uint8_t>(z < 0 ? 1 : z >= s.nz ? 2 : 0);
  };
  const auto wall = [&](int x, int y) {
    if (interior(x, y)) return false;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if (interior(x + dx, y + dy)) return true;
    return false;
  };
  for (int z = -1; z <= s.nz; ++z)
    for (int y = -1; y <= s.ny; ++y)
      for (int x = -1; x <= s.nx; ++x) {
        if (s.unseen && s.unseen(x, y, z)) continue;
        const bool in = interior(x, y);
        if (!in && !wall(x, y)) continue;
        if (in && z >= 0 && z < s.nz) {
          test::setFree(m, {x, y, z});
        } else {
          test::setOccupied(m, {x, y, z}, category(x, y, z));
        }
      }
  return m;
}

bool inDisc(int x, int y, double cx, double cy, double r) {
  return (x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r;
}

/// Holes: a disc in the floor with the 10 layers of unseen air above it (the floor under a
/// robot's path), a rectangle in the ceiling, a patch of the x = -1 wall.
RoomSpec shoeboxWithHoles() {
  RoomSpec s;
  // The floor is linoleum left of x = 40 and carpet (chair) right of it: the floor hole, left,
  // must come out linoleum.
  s.category = [nz = s.nz](int x, int, int z) {
    if (z < 0) return static_cast<std::uint8_t>(x < 40 ? 1 : 7);
    return static_cast<std::uint8_t>(z >= nz ? 2 : 0);
  };
  s.unseen = [nz = s.nz](int x, int y, int z) {
    if (z < 10 && inDisc(x, y, 20, 50, 12)) return true;
    if (z == nz && x >= 30 && x < 60 && y >= 20 && y < 40) return true;
    return x == -1 && y >= 30 && y < 60 && z >= 10 && z < 30;
  };
  return s;
}

std::size_t countCells(const RoomSpec& s, const std::function<bool(int, int, int)>& f) {
  std::size_t n = 0;
  for (int z = -1; z <= s.nz; ++z)
    for (int y = -1; y <= s.ny; ++y)
      for (int x = -1; x <= s.nx; ++x) n += f(x, y, z);
  return n;
}

TEST(AcousticsEnvelope, ShoeboxWithHolesIsRebuiltExactlyWithThePlanesMaterials) {
  const RoomSpec holes = shoeboxWithHoles();
  RoomSpec complete = holes;
  complete.unseen = nullptr;
  const auto open = analyzeRoom(makeRoom(holes), db(), MaterialAssignment::paperDefault());
  const auto full = analyzeRoom(makeRoom(complete), db(), MaterialAssignment::paperDefault());
  ASSERT_TRUE(open.ok()) << open.error().message;
  ASSERT_TRUE(full.ok()) << full.error().message;
  ASSERT_EQ(full->volume.method, VolumeMethod::kEnclosed);
  ASSERT_EQ(open->volume.method, VolumeMethod::kEnvelope) << open->envelope_status;
  EXPECT_EQ(open->envelope_status, "used");
  ASSERT_TRUE(open->envelope.has_value());
  EXPECT_EQ(open->envelope->shape, EnvelopeShape::kRectangle);
  EXPECT_DOUBLE_EQ(open->envelope->yaw_deg, 0.0);
  EXPECT_NEAR(open->envelope->ceiling_z_m - open->envelope->floor_z_m, 3.0, 1e-9);

  // The closed scan is the complete one: same volume, areas, materials, RT60.
  EXPECT_NEAR(open->volume.volume_m3, full->volume.volume_m3, 1e-9);
  EXPECT_NEAR(open->volume.volume_m3, 60.0, 0.002 * 60);
  EXPECT_NEAR(open->surface_area_m2, full->surface_area_m2, 1e-6);
  EXPECT_NEAR(open->surface_area_m2, 94.0, 0.002 * 94);
  ASSERT_EQ(open->materials.size(), full->materials.size());
  for (std::size_t i = 0; i < full->materials.size(); ++i) {
    EXPECT_EQ(open->materials[i].name, full->materials[i].name);
    EXPECT_NEAR(open->materials[i].area_m2, full->materials[i].area_m2, 1e-6);
  }
  for (int b = 0; b < kNumAnalysisBands; ++b) {
    EXPECT_NEAR(open->reverberation.rt60_sabine_s[b], full->reverberation.rt60_sabine_s[b], 1e-9);
    EXPECT_NEAR(open->reverberation.rt60_eyring_s[b], full->reverberation.rt60_eyring_s[b], 1e-9);
  }

  // Inferred: exactly the hole cells of floor (linoleum, not the carpet of the floor's other
  // half), ceiling (plywood) and wall (concrete); each a flat interior face of res^2.
  const double cell_m2 = 0.05 * 0.05;
  const auto floor_hole =
      countCells(holes, [](int x, int y, int z) { return z == -1 && inDisc(x, y, 20, 50, 12); });
  const auto find = [&](const char* name) {
    for (const auto& m : open->materials)
      if (m.name == name) return m;
    ADD_FAILURE() << "no row " << name;
    return MaterialReport{};
  };
  EXPECT_NEAR(find("linoleum").inferred_area_m2, static_cast<double>(floor_hole) * cell_m2, 1e-6);
  EXPECT_NEAR(find("plywood").inferred_area_m2, 30 * 20 * cell_m2, 1e-6);
  EXPECT_NEAR(find("concrete").inferred_area_m2, 30 * 20 * cell_m2, 1e-6);
  EXPECT_DOUBLE_EQ(find("carpet").inferred_area_m2, 0.0);
  EXPECT_DOUBLE_EQ(open->unknown_inferred_area_m2, 0.0);
  EXPECT_NEAR(open->inferred_area_m2, (static_cast<double>(floor_hole) + 2 * 30 * 20) * cell_m2,
              1e-6);
  // The split sums the voxels' float areas.
  EXPECT_NEAR(open->observed_area_m2 + open->inferred_area_m2, open->surface_area_m2, 1e-5);
  for (const auto& m : open->materials)
    EXPECT_NEAR(m.observed_area_m2 + m.inferred_area_m2, m.area_m2, 1e-5) << m.name;

  const auto j = nlohmann::json::parse(reportToJson(*open));
  EXPECT_EQ(j["volume_method"], "envelope");
  EXPECT_EQ(j["envelope"]["shape"], "rectangle");
  EXPECT_DOUBLE_EQ(j["inferred_area_m2"].get<double>(), open->inferred_area_m2);
  EXPECT_TRUE(j["materials"][0].contains("inferred_area_m2"));
  EXPECT_NE(reportToText(*open).find("envelope of floor, ceiling and walls"), std::string::npos);
}

TEST(AcousticsEnvelope, OffKeepsTheObservedFreeVolume) {
  const auto m = makeRoom(shoeboxWithHoles());
  RoomAcousticsOptions o;
  o.envelope.enabled = false;
  const auto r = analyzeRoom(m, db(), MaterialAssignment::paperDefault(), o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->volume.method, VolumeMethod::kObservedFree);
  EXPECT_EQ(r->envelope_status, "off");
  EXPECT_FALSE(r->envelope.has_value());
  EXPECT_DOUBLE_EQ(r->volume.volume_m3, r->volume.observed_free_m3);
  EXPECT_DOUBLE_EQ(r->inferred_area_m2, 0.0);
  EXPECT_EQ(nlohmann::json::parse(reportToJson(*r))["volume_method"], "observed_free");
}

TEST(AcousticsEnvelope, ClosedRoomIsUnchanged) {
  RoomSpec s;
  const auto m = makeRoom(s);
  RoomAcousticsOptions off;
  off.envelope.enabled = false;
  const auto with = analyzeRoom(m, db(), MaterialAssignment::paperDefault());
  const auto without = analyzeRoom(m, db(), MaterialAssignment::paperDefault(), off);
  ASSERT_TRUE(with.ok() && without.ok());
  EXPECT_EQ(with->volume.method, VolumeMethod::kEnclosed);
  EXPECT_EQ(with->envelope_status, "not needed: the scan is closed");
  EXPECT_FALSE(with->envelope.has_value());
  EXPECT_EQ(with->volume.volume_m3, without->volume.volume_m3);
  EXPECT_EQ(with->surface_area_m2, without->surface_area_m2);
  EXPECT_EQ(with->observed_area_m2, with->surface_area_m2);
  EXPECT_EQ(with->inferred_area_m2, 0.0);
  for (int b = 0; b < kNumAnalysisBands; ++b) {
    EXPECT_EQ(with->reverberation.rt60_sabine_s[b], without->reverberation.rt60_sabine_s[b]);
    EXPECT_EQ(with->reverberation.rt60_eyring_s[b], without->reverberation.rt60_eyring_s[b]);
  }
}

TEST(AcousticsEnvelope, LShapedRoomIsCutByItsInnerWalls) {
  // 4 x 5 m minus the 2 x 2.5 m quadrant x >= 40, y >= 50 (voxels), 3 m high; floor hole.
  RoomSpec holes;
  const int ax = 40, ay = 50;
  holes.interior = [nx = holes.nx, ny = holes.ny, ax, ay](int x, int y) {
    return x >= 0 && y >= 0 && x < nx && y < ny && !(x >= ax && y >= ay);
  };
  holes.unseen = [](int x, int y, int z) { return z < 8 && inDisc(x, y, 20, 30, 10); };
  RoomSpec complete = holes;
  complete.unseen = nullptr;
  const auto open = analyzeRoom(makeRoom(holes), db(), MaterialAssignment::paperDefault());
  const auto full = analyzeRoom(makeRoom(complete), db(), MaterialAssignment::paperDefault());
  ASSERT_TRUE(open.ok() && full.ok());
  ASSERT_EQ(open->volume.method, VolumeMethod::kEnvelope) << open->envelope_status;
  EXPECT_EQ(open->envelope->shape, EnvelopeShape::kCutRectangle);
  EXPECT_NEAR(open->volume.volume_m3, full->volume.volume_m3, 1e-9);
  EXPECT_NEAR(open->surface_area_m2, full->surface_area_m2, 1e-6);
  // Closed form through the shell centres: (80 x 100 - 39 x 49) x 60 voxels.
  const double r3 = 0.05 * 0.05 * 0.05;
  EXPECT_NEAR(open->volume.volume_m3, (80.0 * 100 - 39 * 49) * 60 * r3,
              0.005 * open->volume.volume_m3);
  EXPECT_GT(open->envelope->planes[kInnerWallPlane].observed_cells, 0u);
  EXPECT_EQ(open->envelope->planes[kInnerWallPlane].inferred_cells, 0u);
}

TEST(AcousticsEnvelope, PlaneWithoutObservedMaterialIsInferredUnknown) {
  RoomSpec s = shoeboxWithHoles();
  s.category = [nz = s.nz](int, int, int z) {
    return static_cast<std::uint8_t>(z < 0 ? 1 : z >= nz ? kUnknownLabel : 0);
  };
  const auto r = analyzeRoom(makeRoom(s), db(), MaterialAssignment::paperDefault());
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->volume.method, VolumeMethod::kEnvelope);
  EXPECT_NEAR(r->unknown_inferred_area_m2, 30 * 20 * 0.05 * 0.05, 1e-6);
  EXPECT_EQ(r->envelope->inferred_unknown, 30u * 20u);
}

/// A chair in the shoebox with holes: a seat of 9 x 9 cells at z 8-9 (two layers), a back of
/// 9 x 1 cells on its y = 29 side up to z 19. Seen from the +y side, the back hides the seat's
/// part x >= 22, y <= 27 and the air above it (unseen, `hidden`); the rest of the seat is a
/// seen L (the rim along x < 22 and the row y = 28 under the back).
struct ChairScene {
  static constexpr int x0 = 20, x1 = 29, y0 = 20, y1 = 29;  // [x0, x1) x [y0, y1)
  static bool seat(int x, int y, int z) {
    return x >= x0 && x < x1 && y >= y0 && y < y1 && (z == 8 || z == 9);
  }
  static bool back(int x, int y, int z) { return x >= x0 && x < x1 && y == y1 && z >= 8 && z < 20; }
  static bool hidden(int x, int y, int z) {
    return x >= 22 && x < x1 && y >= y0 && y <= 27 && z >= 8 && z < 20;
  }
  static map::VoxelMap make(bool seen_completely) {
    RoomSpec s = shoeboxWithHoles();
    if (!seen_completely) {
      s.unseen = [room = s.unseen](int x, int y, int z) {
        return room(x, y, z) || hidden(x, y, z);
      };
    }
    map::VoxelMap m = makeRoom(s);
    for (int z = 8; z < 20; ++z)
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x < x1; ++x) {
          if (!seen_completely && hidden(x, y, z)) continue;
          if (seat(x, y, z) || back(x, y, z))
            test::setOccupied(m, {x, y, z}, static_cast<std::uint8_t>(Category::kChair));
        }
    return m;
  }
};

TEST(AcousticsEnvelope, HiddenPartOfAFurnitureCrossSectionIsCompletedWithinWhatWasSeen) {
  const auto seen = ChairScene::make(true);
  const auto occluded = ChairScene::make(false);
  const auto full = analyzeRoom(seen, db(), MaterialAssignment::paperDefault());
  const auto open = analyzeRoom(occluded, db(), MaterialAssignment::paperDefault());
  RoomAcousticsOptions no_completion;
  no_completion.envelope.complete_objects = false;
  const auto bare = analyzeRoom(occluded, db(), MaterialAssignment::paperDefault(), no_completion);
  ASSERT_TRUE(full.ok() && open.ok() && bare.ok());
  ASSERT_EQ(open->volume.method, VolumeMethod::kEnvelope) << open->envelope_status;
  const auto carpet = [](const RoomAcousticsReport& r) {
    for (const auto& m : r.materials)
      if (m.name == "carpet") return m;
    ADD_FAILURE() << "no carpet row";
    return MaterialReport{};
  };
  // The hidden seat cells (7 x 8 per layer) are added as chair; the air above them becomes free,
  // so the closed scan is the completely seen one (both also have the room's holes closed).
  EXPECT_EQ(open->envelope->object_cells, 2u * 7 * 8);
  EXPECT_NEAR(carpet(*open).area_m2, carpet(*full).area_m2, 1e-6);
  EXPECT_NEAR(open->surface_area_m2, full->surface_area_m2, 1e-6);
  EXPECT_NEAR(open->volume.volume_m3, full->volume.volume_m3, 1e-9);
  // Inferred: at least the hidden part's top and bottom, 7 x 8 cells less half a cell along its
  // two free edges (8 + 7 cells), each.
  EXPECT_GT(carpet(*open).inferred_area_m2, 2 * (7 * 8 - 0.5 * 15) * 0.05 * 0.05 - 1e-6);
  // Without the completion the hidden seat is air: its top and bottom are missing.
  EXPECT_EQ(bare->envelope->object_cells, 0u);
  EXPECT_LT(carpet(*bare).area_m2, carpet(*full).area_m2 - 2 * 7 * 8 * 0.05 * 0.05 + 1e-6);
  const auto j = nlohmann::json::parse(reportToJson(*open));
  EXPECT_EQ(j["envelope"]["inferred_object_cells"], 2 * 7 * 8);
}

TEST(AcousticsEnvelope, CompletionNeverFillsSeenAirNorLargeRectanglesNorVerticalSections) {
  // An L-shaped table top at z = 14 (or a block of three layers, 13-15), its notch seen free but
  // for the first notch_unseen_cells columns (x) at z = 14.
  const auto l_table = [](std::size_t notch_unseen_cells, double max_rectangle_m2, int layers) {
    RoomSpec s = shoeboxWithHoles();
    const auto top = [](int x, int y) {
      return x >= 30 && x < 60 && y >= 30 && y < 50 && !(x >= 45 && y >= 40);
    };
    s.unseen = [room = s.unseen, notch_unseen_cells](int x, int y, int z) {
      return room(x, y, z) || (z == 14 && x >= 45 &&
                               x < 45 + static_cast<int>(notch_unseen_cells) && y >= 40 && y < 50);
    };
    map::VoxelMap m = makeRoom(s);
    for (int z = 15 - layers / 2 - 1; z < 15 + layers / 2; ++z)
      for (int y = 30; y < 50; ++y)
        for (int x = 30; x < 60; ++x)
          if (top(x, y))
            test::setOccupied(m, {x, y, z}, static_cast<std::uint8_t>(Category::kFurniture));
    RoomAcousticsOptions o;
    o.envelope.object_max_rectangle_m2 = max_rectangle_m2;
    auto r = analyzeRoom(m, db(), MaterialAssignment::paperDefault(), o);
    EXPECT_TRUE(r.ok());
    return r->envelope->object_cells;
  };
  EXPECT_EQ(l_table(0, 2.0, 1), 0u);       // the notch was seen: nothing to add
  EXPECT_EQ(l_table(5, 2.0, 1), 5u * 10);  // 5 unseen notch columns: added
  // A 1.5 x 1 m rectangle is larger than 1 m^2: left alone.
  EXPECT_EQ(l_table(5, 1.0, 1), 0u);
  // The middle layer of a block has occupied cells above and below: a vertical section (the
  // walls of a cabinet), where the scan's extent says nothing about the object's.
  EXPECT_EQ(l_table(5, 2.0, 3), 0u);
}

TEST(AcousticsEnvelope, WithoutACeilingTheObservedFreeVolumeStaysAndTheReportSaysWhy) {
  RoomSpec s;
  s.unseen = [nz = s.nz](int, int, int z) { return z == nz; };
  const auto r = analyzeRoom(makeRoom(s), db(), MaterialAssignment::paperDefault());
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->volume.method, VolumeMethod::kObservedFree);
  EXPECT_EQ(r->envelope_status, "envelope: no ceiling (no surface facing down)");
  EXPECT_NE(reportToText(*r).find("envelope: no ceiling"), std::string::npos);
}

}  // namespace
}  // namespace sonomap::acoustics
