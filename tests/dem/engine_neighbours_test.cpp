// The neighbour list against all pairs: every pair within its cutoff (r_i + r_j + interaction range + skin),
// with the periodic image through which it is near, is listed exactly once, from the particle with the smaller
// id, and nothing else is. Polydisperse beds (radii over a factor of six), so that the candidate search skips the
// cells a small particle cannot reach (System::rebuild_neighbours), in a periodic box and a periodic sector.
#include <gtest/gtest.h>

#include <numbers>
#include <set>
#include <tuple>

#include "engine_test_util.hpp"

namespace rstdem::dem {
namespace {

using Entry = std::tuple<std::int64_t, std::int64_t, int>;  // owner id, partner id, image code

std::multiset<Entry> listed(const System& s) {
  std::multiset<Entry> out;
  const PairList& L = s.pairs;
  for (std::size_t i = 0; i + 1 < L.first.size(); ++i)
    for (std::int32_t k = L.first[i]; k < L.first[i + 1]; ++k)
      out.insert({s.particles.id[i], s.particles.id[static_cast<std::size_t>(L.j[static_cast<std::size_t>(k)])],
                  L.image[static_cast<std::size_t>(k)]});
  return out;
}

// Every (i, image c of j) with id_i < id_j closer than the cutoff, the distance computed as the list computes it.
std::multiset<Entry> all_pairs_within_cutoff(const System& s) {
  std::multiset<Entry> out;
  const Particles& p = s.particles;
  const auto& images = s.images();
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (!(p.id[j] > p.id[i])) continue;
      const double cut = p.radius_m[i] + p.radius_m[j] + s.max_interaction_range_m + s.settings.skin_m;
      for (std::size_t c = 0; c < images.size(); ++c) {
        const Vec3 xj = c == 0 ? p.position_m[j] : images[c].apply(p.position_m[j]);
        if (!((p.position_m[i] - xj).squaredNorm() >= cut * cut)) out.insert({p.id[i], p.id[j], static_cast<int>(c)});
      }
    }
  return out;
}

void expect_list_is_all_pairs(System& s) {
  s.rebuild_neighbours();
  const std::multiset<Entry> got = listed(s), want = all_pairs_within_cutoff(s);
  ASSERT_GT(want.size(), s.particles.size() / 5) << "too few pairs to test anything";
  EXPECT_EQ(got.size(), want.size());
  std::size_t missing = 0, extra = 0;
  for (const Entry& e : want) missing += got.count(e) != want.count(e) ? 1 : 0;
  for (const Entry& e : got) extra += want.count(e) == 0 ? 1 : 0;
  EXPECT_EQ(missing, 0u) << "pairs within their cutoff that the list lacks (or holds twice)";
  EXPECT_EQ(extra, 0u) << "entries beyond their cutoff";
}

const SizeDistribution kWide{1.2e-3, 0.6e-3, 0.4e-3, 2.4e-3, false};  // d from 0.4 to 2.4 mm

TEST(NeighbourList, PolydisperseBoxListsEveryPairWithinItsCutoffOnce) {
  for (double skin : {0.05e-3, 0.3e-3}) {
    System s;
    s.materials = {{1000.0, false}};
    s.settings.skin_m = skin;
    const Vec3 lo(0, 0, 0), hi(0.02, 0.02, 0.012);
    s.set_box_periodicity({true, true, false}, lo, hi);
    PortableRng rng(11);
    InsertionRegion box;
    box.lo = lo, box.hi = hi;
    insert_without_overlap(s, box, sample_diameters(kWide, rng, 900), 0, rng);
    SCOPED_TRACE(skin);
    expect_list_is_all_pairs(s);
  }
}

TEST(NeighbourList, PolydisperseSectorListsEveryPairWithinItsCutoffOnce) {
  System s;
  s.materials = {{1000.0, false}};
  s.settings.skin_m = 0.1e-3;
  s.set_sector_periodicity(Vec3::Zero(), 0.0, std::numbers::pi / 2);
  PortableRng rng(12);
  const InsertionRegion ann = test::quarter_annulus(0.015, 0.03, 0.01);
  insert_without_overlap(s, ann, sample_diameters(kWide, rng, 1200), 0, rng);
  expect_list_is_all_pairs(s);
}

}  // namespace
}  // namespace rstdem::dem
