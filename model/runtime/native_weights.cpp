#include "model/runtime/native_weights.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <zlib.h>

#include "model/data/error.h"

namespace motion {

namespace {

constexpr char kMagic[8] = {'M', 'O', 'T', 'N', 'W', 'G', 'T', '1'};
constexpr uint32_t kVersion = 1;
constexpr uint32_t kMaxNameBytes = 256, kMaxRank = 4;

static_assert(sizeof(float) == 4, "the format stores IEEE float32");

template <class T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));  // the format is little-endian, as is every target here
  out.append(bytes, sizeof(T));
}

// Reads from the file's bytes with every length checked against what is left.
class Cursor {
 public:
  Cursor(const std::string& bytes, const std::string& where) : bytes_(bytes), where_(where) {}
  template <class T>
  T get(const std::string& what) {
    T value;
    std::memcpy(&value, take(sizeof(T), what), sizeof(T));
    return value;
  }
  const char* take(uint64_t n, const std::string& what) {
    if (n > bytes_.size() - offset_)
      fail(what + " needs " + std::to_string(n) + " bytes but " +
           std::to_string(bytes_.size() - offset_) + " are left (truncated file)");
    const char* p = bytes_.data() + offset_;
    offset_ += n;
    return p;
  }
  [[noreturn]] void fail(const std::string& message) const {
    throw ParseError(where_ + ": at byte " + std::to_string(offset_) + ": " + message);
  }
  uint64_t left() const { return bytes_.size() - offset_; }

 private:
  const std::string& bytes_;
  const std::string& where_;
  uint64_t offset_ = 0;
};

}  // namespace

std::string encode_native_weights(const std::vector<NativeTensor>& tensors) {
  std::string out(kMagic, sizeof kMagic);
  put<uint32_t>(out, kVersion);
  put<uint32_t>(out, static_cast<uint32_t>(tensors.size()));
  for (const NativeTensor& t : tensors) {
    put<uint32_t>(out, static_cast<uint32_t>(t.name.size()));
    out += t.name;
    put<uint32_t>(out, static_cast<uint32_t>(t.shape.size()));
    for (int64_t d : t.shape) put<uint32_t>(out, static_cast<uint32_t>(d));
    out.append(reinterpret_cast<const char*>(t.values.data()), t.values.size() * sizeof(float));
  }
  return out;
}

std::vector<NativeTensor> decode_native_weights(const std::string& bytes, const std::string& where) {
  Cursor in(bytes, where);
  if (std::memcmp(in.take(sizeof kMagic, "the magic"), kMagic, sizeof kMagic) != 0)
    in.fail("not a native weights file (magic is not MOTNWGT1)");
  const auto version = in.get<uint32_t>("the version");
  if (version != kVersion)
    in.fail("format version " + std::to_string(version) + " is not the supported " +
            std::to_string(kVersion));
  const auto count = in.get<uint32_t>("the tensor count");
  std::vector<NativeTensor> tensors;
  for (uint32_t i = 0; i < count; ++i) {
    const std::string which = "tensor " + std::to_string(i);
    const auto name_size = in.get<uint32_t>(which + "'s name length");
    if (name_size == 0 || name_size > kMaxNameBytes)
      in.fail(which + " has a name of " + std::to_string(name_size) + " bytes (1 to 256)");
    NativeTensor t;
    t.name.assign(in.take(name_size, which + "'s name"), name_size);
    const std::string named = which + " (" + t.name + ")";
    const auto rank = in.get<uint32_t>(named + "'s rank");
    if (rank < 1 || rank > kMaxRank) in.fail(named + " has rank " + std::to_string(rank) + " (1 to 4)");
    uint64_t count_values = 1;
    for (uint32_t d = 0; d < rank; ++d) {
      const auto size = in.get<uint32_t>(named + "'s shape");
      t.shape.push_back(size);
      count_values *= size;
      if (count_values * sizeof(float) > in.left())
        in.fail(named + " has shape larger than the " + std::to_string(in.left()) +
                " bytes left (truncated or corrupt file)");
    }
    const char* data = in.take(count_values * sizeof(float), named + "'s values");
    t.values.resize(count_values);
    std::memcpy(t.values.data(), data, count_values * sizeof(float));
    for (uint64_t k = 0; k < count_values; ++k)
      if (!std::isfinite(t.values[k]))
        in.fail(named + " value " + std::to_string(k) + " is not finite");
    tensors.push_back(std::move(t));
  }
  if (in.left() != 0) in.fail(std::to_string(in.left()) + " bytes after the last tensor");
  return tensors;
}

std::string read_file_bytes(const std::string& path) {
  std::error_code ec;
  const uint64_t size = std::filesystem::file_size(path, ec);
  if (ec) throw NotFound(path + ": missing");
  if (size > kMaxNativeWeightsBytes)
    throw ParseError(path + ": " + std::to_string(size) + " bytes is more than the 1 GiB limit");
  std::ifstream in(path, std::ios::binary);
  std::string bytes(size, '\0');
  if (!in.read(bytes.data(), static_cast<std::streamsize>(size)))
    throw ParseError(path + ": cannot read " + std::to_string(size) + " bytes");
  return bytes;
}

uint32_t crc32_of(const std::string& bytes) {
  uLong crc = crc32(0L, Z_NULL, 0);
  for (size_t at = 0; at < bytes.size();) {  // zlib takes 32-bit lengths
    const uInt n = static_cast<uInt>(std::min<size_t>(bytes.size() - at, 1u << 30));
    crc = crc32(crc, reinterpret_cast<const Bytef*>(bytes.data() + at), n);
    at += n;
  }
  return static_cast<uint32_t>(crc);
}

std::string crc32_hex(uint32_t crc) {
  char text[9];
  std::snprintf(text, sizeof text, "%08x", crc);
  return text;
}

}  // namespace motion
