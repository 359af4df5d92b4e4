#include "server/jobs/job_store.h"

#include <fcntl.h>
#include <google/protobuf/util/json_util.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "model/data/error.h"

namespace fs = std::filesystem;

namespace motion::server {
namespace {

void fsync_path(const std::string& path, int flags) {
  const int fd = open(path.c_str(), flags | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("cannot open " + path + ": " + std::strerror(errno));
  const int rc = fsync(fd);
  close(fd);
  if (rc != 0) throw std::runtime_error("cannot fsync " + path + ": " + std::strerror(errno));
}

}  // namespace

void fsync_tree(const std::string& dir) {
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    fsync_path(entry.path().string(), entry.is_directory() ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  fsync_path(dir, O_RDONLY | O_DIRECTORY);
}

void fsync_dir(const std::string& dir) { fsync_path(dir, O_RDONLY | O_DIRECTORY); }

JobStore::JobStore(std::string state_dir)
    : jobs_dir_((fs::path(state_dir) / "jobs").string()),
      work_root_((fs::path(state_dir) / "work").string()) {
  std::error_code ec;
  fs::create_directories(jobs_dir_, ec);
  if (!ec) fs::create_directories(work_root_, ec);
  if (ec) throw InvalidArgument("state_dir: cannot create " + state_dir + ": " + ec.message());
}

std::vector<JobRecord> JobStore::load() const {
  std::vector<JobRecord> out;
  std::error_code ec;
  for (fs::directory_iterator it(jobs_dir_, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() != ".json") continue;
    std::ifstream in(it->path());
    const auto j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
    JobRecord r;
    if (j.is_discarded() || !j.is_object() || !j.contains("job") ||
        !google::protobuf::util::JsonStringToMessage(j["job"].dump(), &r.job).ok()) {
      spdlog::error("job record {} does not parse; skipped", it->path().string());
      continue;
    }
    r.pid = j.value("pid", 0);
    r.pid_start = j.value("pid_start", uint64_t{0});
    out.push_back(std::move(r));
  }
  std::sort(out.begin(), out.end(), [](const JobRecord& a, const JobRecord& b) {
    return a.job.created_unix() != b.job.created_unix() ? a.job.created_unix() < b.job.created_unix()
                                                        : a.job.id() < b.job.id();
  });
  return out;
}

void JobStore::save(const JobRecord& r) const {
  std::string job_json;
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  if (!google::protobuf::util::MessageToJsonString(r.job, &job_json, options).ok())
    throw std::runtime_error("job " + r.job.id() + ": cannot encode the record");
  const nlohmann::json j = {{"job", nlohmann::json::parse(job_json)}, {"pid", r.pid},
                            {"pid_start", r.pid_start}};
  const std::string path = (fs::path(jobs_dir_) / (r.job.id() + ".json")).string();
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << j.dump(1) << "\n";
    if (!out.flush()) throw std::runtime_error("cannot write " + tmp);
  }
  fsync_path(tmp, O_RDONLY);
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error("cannot rename " + tmp + ": " + std::strerror(errno));
  fsync_path(jobs_dir_, O_RDONLY | O_DIRECTORY);
}

std::string JobStore::work_dir(const std::string& id) const {
  const fs::path dir = fs::path(work_root_) / id;
  fs::create_directories(dir);
  return dir.string();
}

}  // namespace motion::server
