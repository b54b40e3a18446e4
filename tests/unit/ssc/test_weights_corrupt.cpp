// Weight file reader robustness (conventions §10, §14): every broken file gives a specific
// ErrorCode, with the byte offset and tensor in the context, and never a crash. Run it under
// HENAV_SANITIZE=address;undefined to check the "never a crash" half properly.
#include <gtest/gtest.h>

#include <limits>
#include <set>

#include "henav/core/error.hpp"
#include "henav/ssc/weights.hpp"
#include "weights_test_writer.hpp"

namespace {

using henav::ErrorCode;
using henav::ssc::ReadOptions;
using henav::ssc::WeightFile;
using henav_test::BuiltFile;
using henav_test::expect_error;
using henav_test::reseal;
using henav_test::set_u16;
using henav_test::set_u32;
using henav_test::set_u64;
using henav_test::tiny_writer;
using Bytes = std::vector<std::uint8_t>;

ErrorCode code_of(const Bytes& bytes, const ReadOptions& opts = {}) {
  try {
    WeightFile::from_memory(bytes, opts);
  } catch (const henav::Error& e) {
    return e.code();
  }
  ADD_FAILURE() << "accepted";
  return ErrorCode::Internal;
}

void expect_code(const Bytes& bytes, ErrorCode code, const std::string& needle = {},
                 const ReadOptions& opts = {}) {
  expect_error(
      code, [&] { WeightFile::from_memory(bytes, opts); }, needle);
}

// The codes a corrupt file may produce; anything else (Internal, a std exception) is a bug.
const std::set<ErrorCode> kFileCodes = {
    ErrorCode::BadMagic,         ErrorCode::ByteOrder,     ErrorCode::UnsupportedVersion,
    ErrorCode::Truncated,        ErrorCode::LimitExceeded, ErrorCode::Overflow,
    ErrorCode::DuplicateName,    ErrorCode::BadDType,      ErrorCode::BadOffset,
    ErrorCode::ChecksumMismatch, ErrorCode::ShapeMismatch, ErrorCode::ParseError,
    ErrorCode::Unsupported,
};

// ---- the sweeps ---------------------------------------------------------------------------------

TEST(WeightsCorrupt, TruncationAtEveryOffsetIsTruncated) {
  const Bytes good = tiny_writer().build().bytes;
  for (std::size_t n = 0; n < good.size(); ++n) {
    const Bytes cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n));
    EXPECT_EQ(code_of(cut), ErrorCode::Truncated) << "cut at " << n;
  }
}

TEST(WeightsCorrupt, EveryHeaderByteFlipHasItsCode) {
  const Bytes good = tiny_writer().build().bytes;
  auto expected = [](std::size_t i) -> std::set<ErrorCode> {
    if (i < 8) return {ErrorCode::BadMagic};
    if (i < 10) return {ErrorCode::UnsupportedVersion};
    if (i < 12) return {};  // minor: a newer minor is accepted
    if (i < 14) return {ErrorCode::ByteOrder};
    if (i < 16) return {ErrorCode::BadOffset, ErrorCode::LimitExceeded};  // header size
    if (i < 56) {  // section sizes and offsets, file size
      return {ErrorCode::BadOffset, ErrorCode::LimitExceeded, ErrorCode::Truncated,
              ErrorCode::ChecksumMismatch};
    }
    if (i < 60) return {ErrorCode::ChecksumMismatch};
    return {ErrorCode::UnsupportedVersion};  // reserved
  };
  for (std::size_t i = 0; i < henav::ssc::kWeightHeaderBytes; ++i) {
    for (std::uint8_t mask : {0x01, 0x10, 0x80, 0xFF}) {
      Bytes b = good;
      b[i] ^= mask;
      const auto want = expected(i);
      if (want.empty()) {
        EXPECT_NO_THROW(WeightFile::from_memory(b)) << "byte " << i;
      } else {
        const ErrorCode got = code_of(b);
        EXPECT_TRUE(want.count(got)) << "byte " << i << " mask " << int(mask) << ": "
                                     << henav::to_string(got);
      }
    }
  }
}

TEST(WeightsCorrupt, EveryTableByteFlipIsCaughtByTheCrc) {
  const BuiltFile built = tiny_writer().build();
  for (std::size_t i = built.metadata_offset; i < built.data_offset; ++i) {
    Bytes b = built.bytes;
    b[i] ^= 0x20;
    const ErrorCode got = code_of(b);
    // Table bytes are covered by the CRC; the padding before the data is checked for zeros.
    EXPECT_TRUE(got == ErrorCode::ChecksumMismatch || got == ErrorCode::BadOffset)
        << i << " " << henav::to_string(got);
  }
}

TEST(WeightsCorrupt, EveryTableByteFlipWithoutCrcNeverCrashes) {
  // With the CRC off the parser sees the damage itself: each flip is either harmless or a
  // specific error, never anything else.
  const BuiltFile built = tiny_writer().build();
  ReadOptions no_crc;
  no_crc.verify_checksums = false;
  int rejected = 0;
  for (std::size_t i = built.metadata_offset; i < built.data_offset; ++i) {
    for (std::uint8_t mask : {0x01, 0x08, 0x80, 0xFF}) {
      Bytes b = built.bytes;
      b[i] ^= mask;
      try {
        WeightFile::from_memory(b, no_crc);
      } catch (const henav::Error& e) {
        EXPECT_TRUE(kFileCodes.count(e.code())) << i << ": " << e.what();
        ++rejected;
      }
    }
  }
  EXPECT_GT(rejected, 0);
}

TEST(WeightsCorrupt, EveryDataByteFlipIsAChecksumOrPaddingError) {
  const BuiltFile built = tiny_writer().build();
  const WeightFile ref = WeightFile::from_memory(built.bytes);
  for (std::size_t i = built.data_offset; i < built.bytes.size(); ++i) {
    Bytes b = built.bytes;
    b[i] ^= 0x01;
    bool in_tensor = false;
    for (const auto& t : ref.tensors()) in_tensor |= i >= t.file_offset && i < t.file_offset + t.byte_size;
    EXPECT_EQ(code_of(b), in_tensor ? ErrorCode::ChecksumMismatch : ErrorCode::BadOffset) << i;
  }
}

// ---- header rules -------------------------------------------------------------------------------

TEST(WeightsCorrupt, TextModeTransferIsBadMagic) {
  Bytes b = tiny_writer().build().bytes;
  b.erase(b.begin() + 4);  // CR LF -> LF
  expect_code(b, ErrorCode::BadMagic, "text-mode");
  expect_code(Bytes{'h', 'e', 'l', 'l', 'o'}, ErrorCode::BadMagic, "byte 0");
}

TEST(WeightsCorrupt, BigEndianMarkIsByteOrder) {
  Bytes b = tiny_writer().build().bytes;
  set_u16(b, 12, 0xFFFE);
  expect_code(b, ErrorCode::ByteOrder, "big-endian");
}

TEST(WeightsCorrupt, NewerMajorIsRejectedWithBothVersions) {
  auto w = tiny_writer();
  w.major = 2;
  w.minor = 3;
  expect_code(w.build().bytes, ErrorCode::UnsupportedVersion, "file format v2.3, this henav supports <= v1");
  w.major = 0;
  expect_code(w.build().bytes, ErrorCode::UnsupportedVersion, "v0.3");
}

TEST(WeightsCorrupt, ReservedHeaderBytesMustBeZero) {
  Bytes b = tiny_writer().build().bytes;
  b[62] = 1;
  expect_code(b, ErrorCode::UnsupportedVersion, "reserved");
}

TEST(WeightsCorrupt, FileSizeAgainstTheHeader) {
  Bytes b = tiny_writer().build().bytes;
  b.push_back(0);
  expect_code(b, ErrorCode::BadOffset, "trailing bytes");
  b.pop_back();
  b.pop_back();
  expect_code(b, ErrorCode::Truncated, "header records");
}

TEST(WeightsCorrupt, HeaderSectionGeometry) {
  const Bytes good = tiny_writer().build().bytes;
  Bytes b = good;
  set_u16(b, 14, 56);
  expect_code(b, ErrorCode::BadOffset, "header size 56");
  b = good;
  set_u16(b, 14, 8192);
  expect_code(b, ErrorCode::LimitExceeded, "header size 8192");
  b = good;
  set_u64(b, 16, std::numeric_limits<std::uint64_t>::max());
  expect_code(b, ErrorCode::LimitExceeded, "metadata section");
  b = good;
  set_u64(b, 32, std::uint64_t{1} << 40);
  expect_code(b, ErrorCode::LimitExceeded, "tensor table of");
  b = good;
  set_u64(b, 24, henav_test::get_u64(b, 24) + 8);
  expect_code(b, ErrorCode::BadOffset, "tensor table offset");
  b = good;
  set_u64(b, 40, henav_test::get_u64(b, 40) + 64);
  expect_code(b, ErrorCode::BadOffset, "data offset");
}

TEST(WeightsCorrupt, TableChecksumMismatchAndOptOut) {
  Bytes b = tiny_writer().build().bytes;
  b[64 + 8 + 2] = 'H';  // "henav.arch" -> "Henav.arch", CRC left alone
  expect_code(b, ErrorCode::ChecksumMismatch, "metadata and tensor table CRC32");
  ReadOptions no_crc;
  no_crc.verify_checksums = false;
  const WeightFile wf = WeightFile::from_memory(b, no_crc);
  EXPECT_FALSE(wf.checksums_verified());
  EXPECT_NE(wf.metadata().find("Henav.arch"), nullptr);
}

TEST(WeightsCorrupt, TensorChecksumMismatchNamesTheTensor) {
  auto w = tiny_writer();
  w.tensors[2].crc = 0x12345678;
  const BuiltFile built = w.build();
  try {
    WeightFile::from_memory(built.bytes, {}, "x.hnw");
    FAIL() << "accepted";
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::ChecksumMismatch);
    EXPECT_EQ(e.context(), "x.hnw, byte " + std::to_string(built.tensor_offsets[2]) + ", tensor 'h.f16'");
    EXPECT_NE(e.message().find("0x12345678"), std::string::npos) << e.message();
  }
  ReadOptions no_crc;
  no_crc.verify_checksums = false;
  EXPECT_NO_THROW(WeightFile::from_memory(built.bytes, no_crc));
  w.tensors[2].crc.reset();
  w.tensors[2].with_crc = false;  // the per-tensor CRC is optional
  EXPECT_NO_THROW(WeightFile::from_memory(w.build().bytes));
}

// ---- counts and lengths -------------------------------------------------------------------------

TEST(WeightsCorrupt, HugeCountsAreLimitExceeded) {
  const BuiltFile built = tiny_writer().build();
  auto patched = [&](std::size_t at, std::uint64_t v, int width) {
    Bytes b = built.bytes;
    if (width == 8) set_u64(b, at, v);
    if (width == 4) set_u32(b, at, static_cast<std::uint32_t>(v));
    if (width == 2) set_u16(b, at, static_cast<std::uint16_t>(v));
    reseal(b);
    return b;
  };
  const std::size_t meta = built.metadata_offset;
  const std::size_t table = built.table_offset;
  expect_code(patched(meta, ~std::uint64_t{0}, 8), ErrorCode::LimitExceeded,
              "metadata entries, the limit is");
  expect_code(patched(meta, 1000, 8), ErrorCode::LimitExceeded, "cannot fit");
  expect_code(patched(table, std::uint64_t{1} << 62, 8), ErrorCode::LimitExceeded, "tensors, the limit is");
  expect_code(patched(table, 60000, 8), ErrorCode::LimitExceeded, "cannot fit");
  // Entry 0 is henav.arch (10-byte key, string value): its string length sits at +2+10+1.
  const std::size_t e0 = built.entry_offsets[0];
  expect_code(patched(e0 + 13, 0xFFFFFFFF, 4), ErrorCode::LimitExceeded, "string of 4294967295 bytes");
  expect_code(patched(e0 + 13, 4000, 4), ErrorCode::LimitExceeded, "bytes are left");
  expect_code(patched(e0, 300, 2), ErrorCode::LimitExceeded, "metadata key of 300 bytes");
  expect_code(patched(e0, 0, 2), ErrorCode::ParseError, "empty metadata key");
  // Entry 3 is henav.voxel_size (16-byte key, f64 array): its count at +2+16+1.
  const std::size_t e3 = built.entry_offsets[3];
  expect_code(patched(e3 + 19, std::uint64_t{1} << 50, 8), ErrorCode::LimitExceeded,
              "array elements, the limit");
  expect_code(patched(e3 + 19, 100, 8), ErrorCode::LimitExceeded, "cannot fit");
  // Entry 11 is t.strs (6-byte key, string array).
  const std::size_t e11 = built.entry_offsets[11];
  expect_code(patched(e11 + 9, 1000000, 8), ErrorCode::LimitExceeded, "cannot fit");
  const std::size_t r0 = built.record_offsets[0];
  expect_code(patched(r0, 256, 2), ErrorCode::LimitExceeded, "tensor name of 256 bytes");
}

TEST(WeightsCorrupt, RankAboveEightIsLimitExceeded) {
  auto w = tiny_writer();
  w.tensors.push_back({"deep", 1, std::vector<std::uint64_t>(9, 1), {0, 0, 0x80, 0x3F}});
  expect_code(w.build().bytes, ErrorCode::LimitExceeded, "rank 9, the limit is 8");
  w.tensors.back().shape.resize(8);  // rank 8 is fine
  EXPECT_NO_THROW(WeightFile::from_memory(w.build().bytes));
}

TEST(WeightsCorrupt, SizeArithmeticOverflows) {
  auto w = tiny_writer();
  w.tensors.push_back({"huge", 1, {std::uint64_t{1} << 32, std::uint64_t{1} << 32}, {1, 2, 3, 4}});
  expect_code(w.build().bytes, ErrorCode::Overflow, "does not fit in 64 bits");
  w.tensors.back().shape = {std::uint64_t{1} << 62};  // elements fit, x4 bytes does not
  expect_code(w.build().bytes, ErrorCode::Overflow, "tensor 'huge'");
  // The writer cannot place data near 2^64: write it normally, then patch the record's offset
  // (u16 length, "far", 8 fixed bytes, one dim) to the last aligned offset.
  w.tensors.back() = {"far", 6, {64}, Bytes(64, 0)};
  BuiltFile f = w.build();
  set_u64(f.bytes, f.record_offsets.back() + 2 + 3 + 8 + 8, std::numeric_limits<std::uint64_t>::max() - 63);
  reseal(f.bytes);
  expect_code(f.bytes, ErrorCode::Overflow, "+ size 64 overflows");
}

// ---- names, dtypes, shapes ----------------------------------------------------------------------

TEST(WeightsCorrupt, DuplicateNamesAndKeys) {
  auto w = tiny_writer();
  w.tensors[3].name = "w.f32";
  const BuiltFile built = w.build();
  try {
    WeightFile::from_memory(built.bytes);
    FAIL() << "accepted";
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::DuplicateName);
    EXPECT_NE(e.context().find("byte " + std::to_string(built.record_offsets[3])), std::string::npos)
        << e.context();
    EXPECT_NE(e.context().find("tensor 'w.f32'"), std::string::npos);
  }
  auto k = tiny_writer();
  k.meta.push_back(henav_test::meta_u64("henav.num_classes", 4));
  expect_code(k.build().bytes, ErrorCode::DuplicateName, "metadata key 'henav.num_classes' appears twice");
}

TEST(WeightsCorrupt, UnknownDTypesAndValueTypes) {
  for (std::uint8_t code : {0, 10, 255}) {
    auto w = tiny_writer();
    w.tensors[1].dtype = code;
    const BuiltFile built = w.build();
    const std::size_t rec = built.record_offsets[1];
    expect_code(built.bytes, ErrorCode::BadDType,
                "byte " + std::to_string(rec + 2 + 7) + ", tensor 'idx.i32'");  // "idx.i32" is 7 bytes
  }
  auto m = tiny_writer();
  m.meta[1].type = 9;
  expect_code(m.build().bytes, ErrorCode::BadDType, "unknown metadata value type 9");
}

TEST(WeightsCorrupt, ByteSizeMustMatchTheShape) {
  auto w = tiny_writer();
  w.tensors[0].byte_size = 95;
  expect_code(w.build().bytes, ErrorCode::ShapeMismatch,
              "byte size 95 disagrees with shape [1, 2, 3, 4] of f32 (96 bytes)");
  w = tiny_writer();
  w.tensors[4].shape = {0, 5};
  w.tensors[4].byte_size = 0;
  expect_code(w.build().bytes, ErrorCode::ShapeMismatch, "no elements");
}

TEST(WeightsCorrupt, LayoutAndFlagsOutsideV1) {
  auto w = tiny_writer();
  w.tensors[0].layout = 1;
  expect_code(w.build().bytes, ErrorCode::Unsupported, "layout tag 1");
  w = tiny_writer();
  w.tensors[0].extra_flags = 4;
  expect_code(w.build().bytes, ErrorCode::Unsupported, "flag bits 0x5");
}

TEST(WeightsCorrupt, NamesAndStringsMustBeUtf8) {
  auto w = tiny_writer();
  w.tensors[0].name = "w\xff";
  expect_code(w.build().bytes, ErrorCode::ParseError, "tensor name is not valid UTF-8");
  w = tiny_writer();
  w.meta[0] = henav_test::meta_str("henav.arch", "\xc0\xaf");  // overlong '/'
  expect_code(w.build().bytes, ErrorCode::ParseError, "string value is not valid UTF-8");
  w = tiny_writer();
  w.meta[0] = henav_test::meta_str("henav.arch", "\xed\xa0\x80");  // a surrogate
  expect_code(w.build().bytes, ErrorCode::ParseError, "not valid UTF-8");
}

// ---- offsets and padding ------------------------------------------------------------------------

TEST(WeightsCorrupt, MisalignedOffset) {
  auto w = tiny_writer();
  w.tensors[1].offset = 96 + 8;
  expect_code(w.build().bytes, ErrorCode::BadOffset, "offset 104 is not a multiple of 64");
}

TEST(WeightsCorrupt, OverlappingOffsets) {
  auto w = tiny_writer();
  w.tensors[1].offset = 64;  // w.f32 is 96 bytes at 0
  expect_code(w.build().bytes, ErrorCode::BadOffset, "overlaps the previous tensor, which ends at 96");
  w = tiny_writer();
  w.tensors[2].offset = 0;  // not ascending
  expect_code(w.build().bytes, ErrorCode::BadOffset, "overlaps");
}

TEST(WeightsCorrupt, HolesBeyondAlignmentPadding) {
  auto w = tiny_writer();
  w.tensors[1].offset = 256;  // expected 128
  expect_code(w.build().bytes, ErrorCode::BadOffset, "hole of 128 bytes");
}

TEST(WeightsCorrupt, TensorPastTheDataSection) {
  // Make the last tensor (s.f64, rank 0) claim 200 u8 bytes: the shape agrees, the data does not fit.
  auto w = tiny_writer();
  w.tensors.back() = {"s.u8", 6, {200}, Bytes(8, 0)};
  w.tensors.back().byte_size = 200;
  expect_code(w.build().bytes, ErrorCode::BadOffset, "of the data section, which holds");
}

TEST(WeightsCorrupt, DataSectionLongerThanTheTensors) {
  BuiltFile f = tiny_writer().build();
  f.bytes.resize(f.bytes.size() + 64, 0);
  set_u64(f.bytes, 48, f.bytes.size());
  expect_code(f.bytes, ErrorCode::BadOffset, "the tensors need");
}

TEST(WeightsCorrupt, NonZeroPadding) {
  const BuiltFile f = tiny_writer().build();
  Bytes b = f.bytes;
  b[f.tensor_offsets[0] + 96] = 1;  // after w.f32
  expect_code(b, ErrorCode::BadOffset, "non-zero padding byte after the tensor");
  b = f.bytes;
  b.back() = 1;  // after the last tensor
  expect_code(b, ErrorCode::BadOffset, "tensor 's.f64'");
  b = f.bytes;
  b[f.data_offset - 1] = 1;  // between the table and the data
  expect_code(b, ErrorCode::BadOffset, "after the tensor table");
}

TEST(WeightsCorrupt, UnusedBytesAtSectionEnds) {
  const BuiltFile f = tiny_writer().build();
  Bytes b = f.bytes;
  set_u64(b, f.metadata_offset, 11);  // 12 entries written
  reseal(b);
  expect_code(b, ErrorCode::BadOffset, "unused bytes at the end of the metadata section");
  b = f.bytes;
  set_u64(b, f.table_offset, 5);  // 6 records written
  reseal(b);
  expect_code(b, ErrorCode::BadOffset, "unused bytes at the end of the tensor table");
}

TEST(WeightsCorrupt, SectionEndingInsideARecordIsTruncated) {
  const BuiltFile f = tiny_writer().build();
  Bytes b = f.bytes;
  set_u64(b, f.table_offset, 7);  // one record more than written: the table ends inside it
  reseal(b);
  // 7 records of at least 27 bytes fit in the table, so the count passes and the read runs out.
  expect_code(b, ErrorCode::Truncated, "the tensor table section ends inside");
}

}  // namespace
