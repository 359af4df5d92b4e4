#include "model/net/module_io.h"

#include <filesystem>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "model/data/error.h"

namespace motion {

namespace fs = std::filesystem;

void add_module(torch::serialize::OutputArchive& archive, const torch::nn::Module& module,
                const std::string& prefix) {
  for (const auto& p : module.named_parameters()) archive.write(prefix + "." + p.key(), p.value());
  for (const auto& b : module.named_buffers()) archive.write(prefix + "." + b.key(), b.value(), true);
}

void load_module(const std::string& path, torch::nn::Module& module, const std::string& prefix) {
  if (!fs::exists(path)) throw NotFound(path + ": missing");
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error& e) {
    throw ParseError(path + ": not a readable libtorch archive (truncated or corrupt): " +
                     std::string(e.what_without_backtrace()).substr(0, 200));
  }
  torch::NoGradGuard no_grad;
  auto copy = [&](const std::string& name, torch::Tensor& target, bool buffer) {
    torch::Tensor value;
    bool ok = false;
    try {
      ok = archive.try_read(prefix + "." + name, value, buffer);
    } catch (const c10::Error& e) {
      throw ParseError(path + ": cannot read " + prefix + "." + name + ": " +
                       std::string(e.what_without_backtrace()).substr(0, 200));
    }
    if (!ok) throw ParseError(path + ": missing tensor " + prefix + "." + name);
    if (value.sizes() != target.sizes())
      throw ParseError(fmt::format("{}: tensor {}.{} has shape {} but the manifest's model needs {} "
                                   "(weights of another skeleton or config?)",
                                   path, prefix, name, fmt::join(value.sizes(), "x"),
                                   fmt::join(target.sizes(), "x")));
    if (!torch::isfinite(value).all().item<bool>())
      throw ParseError(path + ": tensor " + prefix + "." + name + " has non-finite values");
    target.copy_(value);
  };
  for (auto& p : module.named_parameters()) copy(p.key(), p.value(), false);
  for (auto& b : module.named_buffers()) copy(b.key(), b.value(), true);
}

}  // namespace motion
