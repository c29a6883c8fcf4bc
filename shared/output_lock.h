#pragma once
// One writer per output: `collect` locks the shards it makes, `train` its run directory. The
// lock is the kernel's (flock), so a process that dies releases it; the file names the owner
// (host and pid) for the error a second process gets, and is removed when the owner is done.
#include <filesystem>
#include <optional>
#include <string>

namespace poce {

class OutputLock {
 public:
  // Takes the lock at `path`, or throws an Error naming `what` (the output), the owner's pid and
  // host, and the lock file.
  OutputLock(std::filesystem::path path, const std::string& what);
  ~OutputLock();
  OutputLock(OutputLock&& other) noexcept;
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;
  OutputLock& operator=(OutputLock&&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // The owner a lock file named when it was taken over: a process that ended without removing it.
  const std::optional<std::string>& stale_owner() const { return stale_owner_; }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  std::optional<std::string> stale_owner_;
};

// "pid 1234 on host-a": what a lock file taken now by this process holds.
std::string this_process_owner();

}  // namespace poce
