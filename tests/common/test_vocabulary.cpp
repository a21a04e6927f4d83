// The shared names of train, grid and report (common/vocabulary.h).
#include <catch2/catch.hpp>

#include "common/vocabulary.h"

using namespace ne;

TEST_CASE("vocabulary: a summary row's method group, the +pretrain rows with their base method", "[unit]") {
  for (const char* m : {"ce", "sop", "npc", "noiseerasar"}) CHECK(vocab::method_group(m) == m);
  CHECK(vocab::method_group("ce+pretrain") == "ce");
  CHECK(vocab::method_group("sop+pretrain") == "sop");
  for (const char* m : {"coteach", "coteach-bone", "ensemble", "ensemble-val"}) CHECK(vocab::method_group(m) == "noiseerasar");
  CHECK(vocab::method_group("mystery").empty());
}

TEST_CASE("vocabulary: noise settings in names and in tables", "[unit]") {
  CHECK(vocab::noise_tag("symmetric", 0.2) == "symmetric20");
  CHECK(vocab::noise_tag("asymmetric", 0.4) == "asymmetric40");
  CHECK(vocab::noise_tag("symmetric", 0.0) == "clean");
  CHECK(vocab::noise_tag("clean", 0.5) == "clean");
  CHECK(vocab::noise_label("symmetric", 0.795) == "symmetric 80%");
  CHECK(vocab::noise_label("instance", 0.0) == "clean");
}
