// Weight file reader: round trips, typed access and binding (docs/weights-format.md).
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "henav/core/error.hpp"
#include "henav/ssc/weights.hpp"
#include "weights_test_writer.hpp"

namespace {

using henav::ErrorCode;
using henav::ssc::BindMode;
using henav::ssc::DType;
using henav::ssc::MetaType;
using henav::ssc::TensorSpec;
using henav::ssc::WeightFile;
using henav_test::expect_error;
using henav_test::tiny_writer;

TEST(WeightsRoundTrip, TensorsOfEveryDTypeAndRank) {
  const auto built = tiny_writer().build();
  const WeightFile wf = WeightFile::from_memory(built.bytes);
  EXPECT_TRUE(wf.checksums_verified());
  EXPECT_EQ(wf.header().version_major, 1);
  EXPECT_EQ(wf.header().version_minor, 0);
  EXPECT_EQ(wf.header().file_size, built.bytes.size());
  EXPECT_EQ(wf.header().data_offset, built.data_offset);
  ASSERT_EQ(wf.tensors().size(), 6u);

  const auto& names = wf.tensors();
  EXPECT_EQ(names[0].name, "w.f32");
  EXPECT_EQ(names[5].name, "s.f64");

  const auto w = wf.f32("w.f32");
  ASSERT_EQ(w.size(), 24u);
  for (std::size_t i = 0; i < w.size(); ++i) EXPECT_EQ(w[i], 0.5f * static_cast<float>(i) - 3.0f);
  EXPECT_EQ(wf.at("w.f32").shape, (std::vector<std::uint64_t>{1, 2, 3, 4}));

  const auto* i32 = wf.find("idx.i32");
  ASSERT_NE(i32, nullptr);
  EXPECT_EQ(i32->dtype, DType::I32);
  EXPECT_EQ(i32->shape, (std::vector<std::uint64_t>{3, 1}));
  const auto ib = wf.bytes(*i32);
  ASSERT_EQ(ib.size(), 12u);
  std::int32_t v[3];
  std::memcpy(v, ib.data(), sizeof v);
  EXPECT_EQ(v[0], -7);
  EXPECT_EQ(v[2], 2147483647);

  const auto& u8 = wf.at("m.u8");
  EXPECT_EQ(u8.dtype, DType::U8);
  EXPECT_EQ(u8.byte_size, 5u);
  EXPECT_EQ(wf.bytes(u8)[4], 255);

  const auto& s = wf.at("s.f64");
  EXPECT_TRUE(s.shape.empty());
  EXPECT_EQ(s.num_elements, 1u);
  EXPECT_EQ(wf.to_f32("s.f64"), std::vector<float>{-2.25f});

  EXPECT_EQ(wf.to_f32("h.f16"), (std::vector<float>{1.0f, -2.0f, 0.5f, 65504.0f}));
  EXPECT_EQ(wf.to_f32("b.bf16"), (std::vector<float>{1.0f, -0.5f}));

  // Every tensor is 64-byte aligned in memory and in the data section.
  for (const auto& t : wf.tensors()) {
    EXPECT_EQ(t.offset % 64, 0u) << t.name;
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(wf.bytes(t).data()) % 64, 0u) << t.name;
    EXPECT_TRUE(t.has_crc32);
    EXPECT_EQ(t.file_offset, wf.header().data_offset + t.offset);
  }
  EXPECT_EQ(wf.find("nope"), nullptr);
}

TEST(WeightsRoundTrip, MetadataOfEveryType) {
  const WeightFile wf = WeightFile::from_memory(tiny_writer().build().bytes);
  const auto& m = wf.metadata();
  EXPECT_EQ(m.size(), 12u);
  EXPECT_EQ(m.entries().front().key, "henav.arch");  // file order kept
  EXPECT_EQ(m.at("henav.arch").as_string(), "tiny");
  EXPECT_EQ(m.at("henav.arch").type(), MetaType::String);
  EXPECT_EQ(m.at("henav.num_classes").as_u64(), 3u);
  EXPECT_EQ(m.at("t.i64").as_i64(), -5);
  EXPECT_EQ(m.at("t.f64").as_f64(), 0.1);
  EXPECT_EQ(m.at("henav.voxel_size").as_f64_array(), (std::vector<double>{0.2, 0.2, 0.2}));
  EXPECT_EQ(m.at("henav.grid_dims").as_u64_array(), (std::vector<std::uint64_t>{8, 8, 4}));
  EXPECT_EQ(m.at("t.i64s").as_i64_array(), (std::vector<std::int64_t>{-1, 0, 1}));
  EXPECT_EQ(m.at("t.strs").as_string_array(), (std::vector<std::string>{"a", "", "\xc3\xbc"}));
  EXPECT_EQ(m.at("t.f64").to_display_string(), "0.1");
  EXPECT_EQ(m.at("henav.voxel_size").to_display_string(), "[0.2, 0.2, 0.2]");
  EXPECT_EQ(m.at("t.strs").to_display_string(), "[\"a\", \"\", \"\xc3\xbc\"]");
  EXPECT_EQ(m.find("absent"), nullptr);
  expect_error(
      ErrorCode::ParseError, [&] { (void)m.at("t.i64").as_string(); }, "expected string");
  expect_error(
      ErrorCode::ParseError, [&] { (void)m.at("absent"); }, "'absent' is missing");

  const auto info = henav::ssc::read_model_info(m);
  EXPECT_EQ(info.arch, "tiny");
  EXPECT_EQ(info.arch_version, 2u);
  EXPECT_EQ(info.num_classes, 3u);
  EXPECT_EQ(info.voxel_size[2], 0.2);
  EXPECT_EQ(info.grid_dims[0], 8u);
  EXPECT_EQ(info.input_layout, "xyzr");
  EXPECT_FALSE(info.has_grid_origin);
}

TEST(WeightsRoundTrip, ModelInfoNamesMissingAndMistypedKeys) {
  auto w = tiny_writer();
  w.meta.erase(w.meta.begin() + 2);  // henav.num_classes
  const WeightFile wf = WeightFile::from_memory(w.build().bytes);
  expect_error(
      ErrorCode::ParseError, [&] { henav::ssc::read_model_info(wf.metadata()); }, "henav.num_classes");

  auto w2 = tiny_writer();
  w2.meta[3] = henav_test::meta_f64s("henav.voxel_size", {0.2, 0.2});
  const WeightFile wf2 = WeightFile::from_memory(w2.build().bytes);
  expect_error(
      ErrorCode::ParseError, [&] { henav::ssc::read_model_info(wf2.metadata()); }, "expected 3");

  auto w3 = tiny_writer();
  w3.meta[3] = henav_test::meta_u64s("henav.voxel_size", {1, 1, 1});  // integers from a JSON writer
  w3.meta.push_back(henav_test::meta_str("henav.grid_origin", "here"));
  const WeightFile wf3 = WeightFile::from_memory(w3.build().bytes);
  expect_error(
      ErrorCode::ParseError, [&] { henav::ssc::read_model_info(wf3.metadata()); },
      "'henav.grid_origin': metadata value is string, expected f64[]");
  w3.meta.pop_back();
  const auto info = henav::ssc::read_model_info(WeightFile::from_memory(w3.build().bytes).metadata());
  EXPECT_EQ(info.voxel_size[0], 1.0);
}

TEST(WeightsRoundTrip, UnknownKeysAndNewerMinorAreAccepted) {
  auto w = tiny_writer();
  w.minor = 7;
  w.header_size = 128;  // a newer minor may extend the header; v1.0 readers skip the extra bytes
  w.meta.push_back(henav_test::meta_str("vendor.future_key", "ignored"));
  const WeightFile wf = WeightFile::from_memory(w.build().bytes);
  EXPECT_EQ(wf.header().version_minor, 7);
  EXPECT_EQ(wf.header().metadata_offset, 128u);
  EXPECT_EQ(wf.f32("w.f32").size(), 24u);
}

TEST(WeightsRoundTrip, EmptyFileHasNoTensors) {
  henav_test::TestWriter w;
  const auto built = w.build();
  EXPECT_EQ(built.bytes.size(), 128u);
  const WeightFile wf = WeightFile::from_memory(built.bytes);
  EXPECT_TRUE(wf.tensors().empty());
  EXPECT_EQ(wf.metadata().size(), 0u);
  EXPECT_EQ(wf.header().data_size, 0u);
}

TEST(WeightsRoundTrip, OpenReadsAFileAndMovesKeepViews) {
  const auto bytes = tiny_writer().build().bytes;
  // ctest runs this in the build tree, so parallel builds never share the file.
  const std::filesystem::path path = "weights_open_test.hnw";
  {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  }
  WeightFile a = WeightFile::open(path.string());
  EXPECT_EQ(a.name(), path.string());
  const float* p = a.f32("w.f32").data();
  WeightFile b = std::move(a);
  EXPECT_EQ(b.f32("w.f32").data(), p);
  EXPECT_EQ(b.f32("w.f32")[1], -2.5f);
  std::filesystem::remove(path);

  expect_error(
      ErrorCode::IoError, [&] { WeightFile::open(path.string()); }, "cannot open");
}

TEST(WeightsRoundTrip, ReadOptionsBoundTheFileSize) {
  henav::ssc::ReadOptions opts;
  opts.max_file_bytes = 100;
  expect_error(
      ErrorCode::LimitExceeded, [&] { WeightFile::from_memory(tiny_writer().build().bytes, opts); },
      "max_file_bytes");
}

TEST(WeightsAccess, WrongDTypeAndMissingTensor) {
  const WeightFile wf = WeightFile::from_memory(tiny_writer().build().bytes, {}, "tiny.hnw");
  expect_error(
      ErrorCode::BadDType, [&] { wf.f32("h.f16"); }, "is f16, expected f32");
  expect_error(
      ErrorCode::BadDType, [&] { wf.to_f32("idx.i32"); }, "not a floating-point");
  try {
    wf.at("ghost");
    FAIL() << "no throw";
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::MissingTensor);
    EXPECT_NE(e.context().find("tiny.hnw"), std::string::npos);
    EXPECT_NE(e.context().find("tensor 'ghost'"), std::string::npos);
  }
}

std::vector<TensorSpec> tiny_spec() {
  return {
      {"w.f32", DType::F32, {1, 2, 3, 4}}, {"idx.i32", DType::I32, {3, 1}}, {"h.f16", DType::F16, {4}},
      {"b.bf16", DType::BF16, {2}},        {"m.u8", DType::U8, {5}},        {"s.f64", DType::F64, {}},
  };
}

TEST(WeightsBind, StrictBindingOfTheFullSpec) {
  const WeightFile wf = WeightFile::from_memory(tiny_writer().build().bytes);
  const auto spec = tiny_spec();
  const auto bound = wf.bind(spec);
  ASSERT_EQ(bound.tensors.size(), spec.size());
  EXPECT_TRUE(bound.unused.empty());
  for (std::size_t i = 0; i < spec.size(); ++i) {
    EXPECT_EQ(bound.tensors[i].info->name, spec[i].name);
    EXPECT_EQ(bound.tensors[i].data, wf.bytes(*bound.tensors[i].info).data());
  }
  EXPECT_EQ(bound.tensors[0].f32()[0], -3.0f);
}

TEST(WeightsBind, MissingTensor) {
  const WeightFile wf = WeightFile::from_memory(tiny_writer().build().bytes);
  auto spec = tiny_spec();
  spec.push_back({"extra.weight", DType::F32, {16, 10}});
  expect_error(
      ErrorCode::MissingTensor, [&] { wf.bind(spec); }, "'extra.weight' (f32 [16, 10]) is missing");
}

TEST(WeightsBind, ShapeMismatchStatesBothShapes) {
  const WeightFile wf = WeightFile::from_memory(tiny_writer().build().bytes);
  auto spec = tiny_spec();
  spec[0].shape = {1, 2, 4, 3};
  expect_error(
      ErrorCode::ShapeMismatch, [&] { wf.bind(spec); },
      "tensor 'w.f32': the model expects shape [1, 2, 4, 3], the file has [1, 2, 3, 4]");
  spec[0].shape = {1, 2, 3, 4};
  spec[5].shape = {1};  // scalar in the file
  expect_error(
      ErrorCode::ShapeMismatch, [&] { wf.bind(spec); }, "expects shape [1], the file has []");
}

TEST(WeightsBind, DTypeMismatchStatesBothDTypes) {
  const WeightFile wf = WeightFile::from_memory(tiny_writer().build().bytes);
  auto spec = tiny_spec();
  spec[2].dtype = DType::F32;
  expect_error(
      ErrorCode::BadDType, [&] { wf.bind(spec); }, "expects dtype f32, the file has f16");
}

TEST(WeightsBind, UnexpectedTensorInStrictModeOnly) {
  const WeightFile wf = WeightFile::from_memory(tiny_writer().build().bytes);
  auto spec = tiny_spec();
  spec.erase(spec.begin() + 4);  // m.u8
  expect_error(
      ErrorCode::UnexpectedTensor, [&] { wf.bind(spec); }, "'m.u8' is not used by the model");
  const auto bound = wf.bind(spec, BindMode::Lenient);
  EXPECT_EQ(bound.tensors.size(), 5u);
  EXPECT_EQ(bound.unused, std::vector<std::string>{"m.u8"});
}

TEST(WeightsBind, ListsEveryProblemMissingFirst) {
  const WeightFile wf = WeightFile::from_memory(tiny_writer().build().bytes);
  std::vector<TensorSpec> spec = {{"w.f32", DType::F32, {24}}, {"ghost", DType::F32, {1}}};
  try {
    wf.bind(spec);
    FAIL() << "no throw";
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::MissingTensor);
    const std::string msg = e.message();
    EXPECT_EQ(msg.find("tensor 'ghost'"), 0u) << msg;
    EXPECT_NE(msg.find("expects shape [24]"), std::string::npos) << msg;
    EXPECT_NE(msg.find("'s.f64' is not used"), std::string::npos) << msg;
    EXPECT_NE(e.context().find("tensor 'ghost'"), std::string::npos);
  }
}

TEST(WeightsBind, SpecNamingATensorTwiceIsInvalid) {
  const WeightFile wf = WeightFile::from_memory(tiny_writer().build().bytes);
  auto spec = tiny_spec();
  spec.push_back(spec[0]);
  expect_error(
      ErrorCode::InvalidArgument, [&] { wf.bind(spec); }, "twice");
}

TEST(WeightsTypes, NamesAndSizes) {
  EXPECT_EQ(henav::ssc::to_string(DType::BF16), "bf16");
  EXPECT_EQ(henav::ssc::dtype_size(DType::I64), 8u);
  EXPECT_EQ(henav::ssc::dtype_size(DType::F16), 2u);
  EXPECT_FALSE(henav::ssc::is_valid_dtype(0));
  EXPECT_TRUE(henav::ssc::is_valid_dtype(9));
  EXPECT_FALSE(henav::ssc::is_valid_dtype(10));
  EXPECT_EQ(henav::ssc::shape_to_string({}), "[]");
  EXPECT_EQ(henav::ssc::to_string(MetaType::StringArray), "string[]");
  EXPECT_EQ(henav::to_string(ErrorCode::ChecksumMismatch), "ChecksumMismatch");
}

}  // namespace
