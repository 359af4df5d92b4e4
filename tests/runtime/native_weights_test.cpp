// The native weights file: written by training and by `motion-train export`, and every way a
// file can be wrong gives an error naming the file and what is wrong.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "../run_tool.h"
#include "model/data/error.h"
#include "model/net/motion_vae.h"
#include "model/runtime/native_generator.h"
#include "model/runtime/native_weights.h"
#include "model/train/checkpoint.h"
#include "native_fixtures.h"

namespace motion {
namespace {

namespace fs = std::filesystem;

nlohmann::json read_json(const fs::path& p) { return nlohmann::json::parse(std::ifstream(p)); }
void write_text(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

// A copy of a tiny checkpoint whose native file is replaced by `bytes`, recorded with its CRC
// (so the error is the one of the content, not of the checksum).
std::string with_native_bytes(const std::string& model, const std::string& name, const std::string& bytes) {
  const fs::path dir = test::temp_path(name);
  fs::remove_all(dir);
  fs::copy(model, dir);
  write_text(dir / kNativeWeightsFile, bytes);
  nlohmann::json m = read_json(dir / "manifest.json");
  m["native_weights"]["crc32"] = crc32_hex(crc32_of(bytes));
  write_text(dir / "manifest.json", m.dump());
  return dir.string();
}

template <class Error>
std::string load_error(const std::string& dir) {
  try {
    load_native_generator(dir);
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "loading " << dir << " did not throw the expected error";
  return "";
}

TEST(NativeWeights, EncodeDecodeRoundTrips) {
  const std::vector<NativeTensor> tensors = {{"a.weight", {2, 3}, {1, 2, 3, 4, 5, 6}},
                                             {"a.bias", {2}, {-1, 0.5f}}};
  const auto back = decode_native_weights(encode_native_weights(tensors), "x");
  ASSERT_EQ(back.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back[i].name, tensors[i].name);
    EXPECT_EQ(back[i].shape, tensors[i].shape);
    EXPECT_EQ(back[i].values, tensors[i].values);
  }
}

TEST(NativeWeights, TrainingRecordsTheFileAndItsChecksum) {
  const std::string dir = testing::tiny_model("adain");
  const nlohmann::json m = read_json(fs::path(dir) / "manifest.json");
  ASSERT_TRUE(m.contains("native_weights"));
  const std::string bytes = read_file_bytes((fs::path(dir) / kNativeWeightsFile).string());
  EXPECT_EQ(m["native_weights"]["file"], kNativeWeightsFile);
  EXPECT_EQ(m["native_weights"]["crc32"], crc32_hex(crc32_of(bytes)));
  EXPECT_EQ(m["native_weights"]["bytes"], bytes.size());
}

// The shipped weights.native holds exactly the VAE of the shipped weights.pt (what
// `motion-train export` writes from it, docs/NATIVE_WEIGHTS.md): a stale or damaged native file,
// or one exported from another checkpoint, fails here naming the first tensor that differs.
TEST(NativeWeights, ShippedModelHasASmallNativeFile) {
  const fs::path dir = testing::kShippedModel;
  const fs::path file = dir / kNativeWeightsFile;
  ASSERT_TRUE(fs::exists(file));
  EXPECT_LT(fs::file_size(file), fs::file_size(dir / "weights.pt"));
  const ModelSpec spec = read_model_spec(dir.string());
  MotionVae vae(spec.train.model, PoseShape::make(spec.layout.joint_of, spec.normalizer.constant));
  load_module((dir / "weights.pt").string(), *vae, "vae");
  const auto want = decode_native_weights(native_weights_bytes(*vae), "weights.pt");
  const auto got = decode_native_weights(read_file_bytes(file.string()), file.string());
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    ASSERT_EQ(got[i].name, want[i].name);
    ASSERT_EQ(got[i].shape, want[i].shape) << want[i].name;
    size_t differ = 0;
    for (size_t v = 0; v < want[i].values.size(); ++v) differ += got[i].values[v] != want[i].values[v];
    ASSERT_EQ(differ, 0u) << want[i].name << ": values differ from weights.pt's";
  }
  EXPECT_NO_THROW(load_native_generator(dir.string()));
}

TEST(NativeWeights, ExportWritesTheFileForAnOldCheckpoint) {
  const fs::path dir = test::temp_path("native_export");
  fs::remove_all(dir);
  fs::copy(testing::tiny_model("gru"), dir);
  fs::remove(dir / kNativeWeightsFile);
  nlohmann::json m = read_json(dir / "manifest.json");
  m.erase("native_weights");
  write_text(dir / "manifest.json", m.dump());
  EXPECT_NE(load_error<NotFound>(dir.string()).find("motion-train export"), std::string::npos);
  std::string output;
  const std::string tool = std::string(MOTION_BINARY_DIR) + "/model/tools/motion-train";
  ASSERT_EQ(test::run_tool(tool, "export " + dir.string(), output), 0) << output;
  EXPECT_NO_THROW(load_native_generator(dir.string()));
  EXPECT_EQ(read_json(dir / "manifest.json")["seeds"], m["seeds"]);  // the rest is kept
  EXPECT_NE(test::run_tool(tool, "export " + (dir / "nothing").string(), output), 0);
  EXPECT_NE(output.find("does not exist"), std::string::npos) << output;
}

TEST(NativeWeights, MissingFileIsNamed) {
  const fs::path dir = test::temp_path("native_missing");
  fs::remove_all(dir);
  fs::copy(testing::tiny_model("none"), dir);
  fs::remove(dir / kNativeWeightsFile);
  const std::string e = load_error<NotFound>(dir.string());
  EXPECT_NE(e.find(kNativeWeightsFile), std::string::npos) << e;
  EXPECT_NE(e.find("missing"), std::string::npos) << e;
}

TEST(NativeWeights, ChecksumMismatchIsNamed) {
  const std::string model = testing::tiny_model("none");
  std::string bytes = read_file_bytes((fs::path(model) / kNativeWeightsFile).string());
  const fs::path dir = with_native_bytes(model, "native_crc", bytes);
  bytes[bytes.size() / 2] ^= 0x10;
  write_text(dir / kNativeWeightsFile, bytes);  // the manifest keeps the old checksum
  const std::string e = load_error<ParseError>(dir.string());
  EXPECT_NE(e.find("CRC-32"), std::string::npos) << e;
  EXPECT_NE(e.find("does not match the manifest"), std::string::npos) << e;
}

TEST(NativeWeights, TruncatedFileNamesTheTensor) {
  const std::string model = testing::tiny_model("none");
  const std::string bytes = read_file_bytes((fs::path(model) / kNativeWeightsFile).string());
  const std::string e = load_error<ParseError>(
      with_native_bytes(model, "native_truncated", bytes.substr(0, bytes.size() - 10)));
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;
  EXPECT_NE(e.find("decoder.head"), std::string::npos) << e;  // the last tensor is cut
}

TEST(NativeWeights, WrongShapeNamesTheTensorAndBothShapes) {
  const std::string model = testing::tiny_model("none");
  auto tensors = decode_native_weights(read_file_bytes((fs::path(model) / kNativeWeightsFile).string()), "x");
  for (NativeTensor& t : tensors)
    if (t.name == "decoder.adaptive2.conv.weight") t.shape = {16, 48, 1};  // same values, other shape
  const std::string e = load_error<ParseError>(with_native_bytes(model, "native_shape", encode_native_weights(tensors)));
  EXPECT_NE(e.find("decoder.adaptive2.conv.weight has shape 16x48x1"), std::string::npos) << e;
  EXPECT_NE(e.find("needs 16x16x3"), std::string::npos) << e;
}

TEST(NativeWeights, MissingAndExtraTensorsAreNamed) {
  const std::string model = testing::tiny_model("none");
  auto tensors = decode_native_weights(read_file_bytes((fs::path(model) / kNativeWeightsFile).string()), "x");
  auto without = tensors;
  without.erase(without.begin());
  std::string e = load_error<ParseError>(with_native_bytes(model, "native_without", encode_native_weights(without)));
  EXPECT_NE(e.find("missing tensor " + tensors.front().name), std::string::npos) << e;
  tensors.push_back({"gru.weight_ih", {48, 16}, std::vector<float>(48 * 16)});
  e = load_error<ParseError>(with_native_bytes(model, "native_extra", encode_native_weights(tensors)));
  EXPECT_NE(e.find("gru.weight_ih (48x16) is not part of the manifest's model"), std::string::npos) << e;
}

TEST(NativeWeights, CorruptHeaderGivesAClearErrorNotAGiantAllocation) {
  std::string bytes = encode_native_weights({{"w", {4, 4}, std::vector<float>(16, 1.0f)}});
  EXPECT_THROW(decode_native_weights("not a weights file", "f"), ParseError);
  std::string huge = bytes;
  const uint32_t big = 0xffffffffu;
  std::memcpy(&huge[8 + 4 + 4 + 4 + 1 + 4], &big, 4);  // the first dimension of tensor "w"
  try {
    decode_native_weights(huge, "f.native");
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("tensor 0 (w) has shape larger than"), std::string::npos) << e.what();
  }
  std::string nan = bytes;
  const float inf = INFINITY;
  std::memcpy(&nan[nan.size() - 4], &inf, 4);
  EXPECT_THROW(decode_native_weights(nan, "f"), ParseError);
  EXPECT_THROW(decode_native_weights(bytes + "x", "f"), ParseError);  // trailing bytes
}

}  // namespace
}  // namespace motion
