#include "ptm/hw/register_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace ptm::hw {
namespace {

TEST(RegisterField, RoundTripsEveryWidthSignAndWordOrder) {
  std::mt19937_64 rng(7);
  for (int words : {1, 2}) {
    for (bool is_signed : {true, false}) {
      for (WordOrder order : {WordOrder::kHighFirst, WordOrder::kLowFirst}) {
        RegisterField f;
        f.address = 10;
        f.num_words = words;
        f.is_signed = is_signed;
        f.word_order = order;
        std::uniform_int_distribution<int64_t> counts(f.MinCounts(), f.MaxCounts());
        for (int64_t c : {f.MinCounts(), f.MaxCounts(), int64_t{0}, counts(rng), counts(rng)}) {
          uint16_t w[2] = {0, 0};
          f.EncodeCounts(c, w);
          EXPECT_EQ(f.DecodeCounts(w), c) << words << " words, signed " << is_signed;
        }
      }
    }
  }
}

TEST(RegisterField, WordOrderPlacesTheHighWord) {
  RegisterField f;
  f.address = 0;
  f.num_words = 2;
  uint16_t w[2];
  f.EncodeCounts(0x12345678, w);
  EXPECT_EQ(w[0], 0x1234);
  EXPECT_EQ(w[1], 0x5678);
  f.word_order = WordOrder::kLowFirst;
  f.EncodeCounts(0x12345678, w);
  EXPECT_EQ(w[0], 0x5678);
  EXPECT_EQ(w[1], 0x1234);
  f.EncodeCounts(-2, w);  // two's complement across both words
  EXPECT_EQ(w[0], 0xFFFE);
  EXPECT_EQ(w[1], 0xFFFF);
  EXPECT_EQ(f.DecodeCounts(w), -2);
}

TEST(RegisterField, ScalesAndRejectsValuesThatDoNotFit) {
  RegisterField f;
  f.address = 0;
  f.num_words = 1;
  f.scale = 2 * M_PI / 4096;
  int64_t c = 0;
  ASSERT_TRUE(f.ToCounts(M_PI / 2, &c));
  EXPECT_EQ(c, 1024);
  EXPECT_NEAR(f.FromCounts(c), M_PI / 2, 1e-12);
  EXPECT_FALSE(f.ToCounts(1e6, &c));       // past int16
  EXPECT_FALSE(f.ToCounts(NAN, &c));
  f.is_signed = false;
  EXPECT_FALSE(f.ToCounts(-0.1, &c));      // negative into unsigned
  f.offset = -M_PI;                        // unsigned with an offset holds [-pi, ...)
  ASSERT_TRUE(f.ToCounts(-0.1, &c));
  EXPECT_NEAR(f.FromCounts(c), -0.1, f.scale / 2);
}

TEST(RegisterMap, DefaultIsValidAndChecksCatchMistakes) {
  std::string why;
  RegisterMap m = RegisterMap::Default();
  ASSERT_TRUE(m.Check(&why)) << why;

  RegisterMap overlap = m;
  overlap.actual_velocity.address = 9;  // overlaps actual_position [8, 9]
  EXPECT_FALSE(overlap.Check(&why));
  EXPECT_NE(why.find("overlaps actual_position"), std::string::npos) << why;

  RegisterMap missing = m;
  missing.actual_position.address = -1;
  EXPECT_FALSE(missing.Check(&why));
  EXPECT_NE(why.find("actual_position"), std::string::npos) << why;

  RegisterMap bad_scale = m;
  bad_scale.target_position.scale = 0.0;
  EXPECT_FALSE(bad_scale.Check(&why));
  EXPECT_NE(why.find("target_position.scale"), std::string::npos) << why;

  RegisterMap input_write = m;
  input_write.control.table = RegisterTable::kInput;
  EXPECT_FALSE(input_write.Check(&why));

  RegisterMap bits = m;
  bits.status_homed_bit = 16;
  EXPECT_FALSE(bits.Check(&why));
  EXPECT_NE(why.find("status_homed_bit"), std::string::npos) << why;

  RegisterMap same = m;
  same.control_home = same.control_enable;
  EXPECT_FALSE(same.Check(&why));

  RegisterMap other_table = m;  // the same address in another table is no overlap
  other_table.actual_velocity.table = RegisterTable::kInput;
  other_table.actual_velocity.address = 4;
  EXPECT_TRUE(other_table.Check(&why)) << why;
}

}  // namespace
}  // namespace ptm::hw
