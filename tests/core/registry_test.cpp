#include <algorithm>
#include <string>

#include <gtest/gtest.h>

#include "engine/core/registry.h"

namespace mrfs::core {
namespace {

struct Position {
  float x = 0, y = 0;
};
struct Velocity {
  float dx = 0, dy = 0;
};
struct Tag {
  std::string label;
};

TEST(Registry, CreatesDistinctLiveEntities) {
  Registry r;
  Entity a = r.create(), b = r.create();
  EXPECT_NE(a, b);
  EXPECT_TRUE(r.alive(a));
  EXPECT_TRUE(r.alive(b));
  EXPECT_EQ(r.alive_count(), 2u);
  EXPECT_FALSE(r.alive(null_entity));
}

TEST(Registry, StaleIdIsDetectedAfterSlotReuse) {
  Registry r;
  Entity a = r.create();
  r.emplace<Position>(a, 1.0f, 2.0f);
  r.destroy(a);
  EXPECT_FALSE(r.alive(a));
  Entity b = r.create();  // reuses a's slot with a new generation
  EXPECT_EQ(b.index, a.index);
  EXPECT_NE(b.generation, a.generation);
  EXPECT_FALSE(r.alive(a));
  EXPECT_TRUE(r.alive(b));
  EXPECT_EQ(r.try_get<Position>(a), nullptr);
  EXPECT_FALSE(r.has<Position>(b)) << "components of the destroyed entity must not leak";
  EXPECT_THROW(r.get<Position>(a), LogicError);
  EXPECT_THROW(r.destroy(a), LogicError);
  EXPECT_THROW(r.emplace<Position>(a), LogicError);
}

TEST(Registry, EmplaceGetRemove) {
  Registry r;
  Entity e = r.create();
  r.emplace<Position>(e, 3.0f, 4.0f);
  EXPECT_TRUE(r.has<Position>(e));
  EXPECT_FLOAT_EQ(r.get<Position>(e).y, 4.0f);
  EXPECT_THROW(r.emplace<Position>(e), LogicError) << "a second component of one type";
  r.remove<Position>(e);
  EXPECT_FALSE(r.has<Position>(e));
  EXPECT_THROW(r.get<Position>(e), LogicError);
}

TEST(Registry, SwapAndPopKeepsOtherComponents) {
  Registry r;
  std::vector<Entity> es;
  for (int i = 0; i < 10; ++i) {
    es.push_back(r.create());
    r.emplace<Position>(es.back(), float(i), 0.0f);
  }
  r.remove<Position>(es[2]);
  r.destroy(es[5]);
  for (int i = 0; i < 10; ++i) {
    if (i == 2 || i == 5) continue;
    ASSERT_TRUE(r.has<Position>(es[size_t(i)]));
    EXPECT_FLOAT_EQ(r.get<Position>(es[size_t(i)]).x, float(i));
  }
}

TEST(Registry, ViewVisitsOnlyEntitiesWithAllComponents) {
  Registry r;
  Entity both = r.create(), only_pos = r.create(), only_vel = r.create();
  r.emplace<Position>(both);
  r.emplace<Velocity>(both, 1.0f, 1.0f);
  r.emplace<Position>(only_pos);
  r.emplace<Velocity>(only_vel);
  std::vector<Entity> seen;
  r.view<Position, Velocity>().each([&](Entity e, Position& p, Velocity& v) {
    p.x += v.dx;
    seen.push_back(e);
  });
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0], both);
  EXPECT_FLOAT_EQ(r.get<Position>(both).x, 1.0f);
  EXPECT_EQ(r.view<Position>().entities().size(), 2u);
  EXPECT_EQ((r.view<Position, Velocity, Tag>().entities().size()), 0u);
}

TEST(Registry, DestroyingDuringIterationIsSafe) {
  Registry r;
  std::vector<Entity> es;
  for (int i = 0; i < 20; ++i) {
    es.push_back(r.create());
    r.emplace<Position>(es.back(), float(i), 0.0f);
  }
  int visits = 0;
  r.view<Position>().each([&](Entity e, Position& p) {
    ++visits;
    // Destroy this entity and an unvisited one further on.
    const int i = int(p.x);
    r.destroy(e);
    if (i % 2 == 0 && i + 1 < 20 && r.alive(es[size_t(i + 1)])) r.destroy(es[size_t(i + 1)]);
  });
  EXPECT_EQ(r.alive_count(), 0u);
  EXPECT_LE(visits, 20);
  EXPECT_GE(visits, 10);
}

TEST(Registry, CreatingDuringIterationDoesNotVisitNewEntities) {
  Registry r;
  for (int i = 0; i < 5; ++i) r.emplace<Position>(r.create());
  int visits = 0;
  r.view<Position>().each([&](Entity, Position&) {
    ++visits;
    for (int k = 0; k < 3; ++k) r.emplace<Position>(r.create());  // may grow the pool
  });
  EXPECT_EQ(visits, 5);
  EXPECT_EQ(r.view<Position>().entities().size(), 20u);
}

TEST(Registry, RemovingAComponentDuringIterationSkipsThatEntity) {
  Registry r;
  Entity a = r.create(), b = r.create();
  for (Entity e : {a, b}) {
    r.emplace<Position>(e);
    r.emplace<Velocity>(e);
  }
  int visits = 0;
  r.view<Position, Velocity>().each([&](Entity e, Position&, Velocity&) {
    ++visits;
    r.remove<Velocity>(e == a ? b : a);
  });
  EXPECT_EQ(visits, 1);
}

}  // namespace
}  // namespace mrfs::core
