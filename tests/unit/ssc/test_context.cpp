#include <gtest/gtest.h>

#include "henav/ssc/context.hpp"

TEST(Context, IsaIsCappedAndReferenceForcesScalar) {
  henav::ssc::Context ctx;
  EXPECT_LE(static_cast<int>(ctx.isa()), static_cast<int>(henav::ssc::detect_isa()));
  ctx.max_isa = henav::ssc::Isa::Scalar;
  EXPECT_EQ(ctx.isa(), henav::ssc::Isa::Scalar);
  ctx.max_isa = henav::ssc::Isa::Avx512;
  ctx.force_reference = true;
  EXPECT_EQ(ctx.isa(), henav::ssc::Isa::Scalar);
  EXPECT_EQ(henav::ssc::to_string(henav::ssc::Isa::Avx2), "avx2");
}
