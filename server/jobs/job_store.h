#pragma once
// Durable job records: one JSON file per job under STATE/jobs/, each written to a temporary
// file, fsynced, renamed into place and the directory fsynced, so a crash at any moment leaves
// the old record or the new one. Each job's working files live in STATE/work/ID/.
#include <sys/types.h>

#include <cstdint>
#include <string>
#include <vector>

#include "motion/v1/jobs.pb.h"

namespace motion::server {

struct JobRecord {
  v1::Job job;
  pid_t pid = 0;             // the running child; 0 when none
  uint64_t pid_start = 0;    // its start time (process_start_time), so a reused pid is not it
};

class JobStore {
 public:
  // Creates STATE/jobs and STATE/work; throws InvalidArgument when it cannot.
  explicit JobStore(std::string state_dir);
  // Every record, oldest first; an unreadable one is logged and skipped.
  std::vector<JobRecord> load() const;
  // Throws std::runtime_error when the record cannot be written.
  void save(const JobRecord& record) const;
  // STATE/work/ID, created.
  std::string work_dir(const std::string& id) const;

 private:
  std::string jobs_dir_, work_root_;
};

// fsyncs every file and directory under `dir`, then `dir`: a tree about to be renamed into place
// is on disk first. Throws std::runtime_error.
void fsync_tree(const std::string& dir);
// fsyncs a directory, so a rename in it is on disk.
void fsync_dir(const std::string& dir);

}  // namespace motion::server
