#pragma once
// The flat weights file of the native engine (docs/NATIVE_WEIGHTS.md): a small header, then named
// float32 tensors with their shapes, little-endian. Torch-free; motion-train writes it beside
// weights.pt and the manifest records its name and CRC-32.
#include <cstdint>
#include <string>
#include <vector>

namespace motion {

struct NativeTensor {
  std::string name;            // the torch parameter name, e.g. "decoder.adaptive0.conv.weight"
  std::vector<int64_t> shape;  // torch's shape
  std::vector<float> values;   // row-major, product(shape) values
};

inline constexpr char kNativeWeightsFile[] = "weights.native";

// Serialises tensors into the file format (for writing and for the manifest's checksum).
std::string encode_native_weights(const std::vector<NativeTensor>& tensors);
// Parses a file's bytes; `where` (the path) starts every ParseError, which names the tensor and
// byte offset of the problem. Sizes are checked against the bytes left before anything is read.
std::vector<NativeTensor> decode_native_weights(const std::string& bytes, const std::string& where);

// The whole file (NotFound if missing, ParseError if larger than kMaxNativeWeightsBytes).
std::string read_file_bytes(const std::string& path);
inline constexpr uint64_t kMaxNativeWeightsBytes = 1ull << 30;

uint32_t crc32_of(const std::string& bytes);
std::string crc32_hex(uint32_t crc);  // 8 lowercase hex digits, as the manifest stores it

}  // namespace motion
