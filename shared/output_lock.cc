#include "shared/output_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string_view>

#include "shared/error.h"

namespace poce {

namespace {

std::string read_owner(int fd) {
  char text[256];
  const ssize_t n = pread(fd, text, sizeof text - 1, 0);
  std::string owner(text, n > 0 ? static_cast<size_t>(n) : 0);
  while (!owner.empty() && (owner.back() == '\n' || owner.back() == ' ')) owner.pop_back();
  return owner;
}

// Whether `fd` is still the file at `path` (its last owner may have removed it after we opened it).
bool is_file_at(int fd, const std::filesystem::path& path) {
  struct stat held, named;
  return fstat(fd, &held) == 0 && stat(path.c_str(), &named) == 0 && held.st_dev == named.st_dev && held.st_ino == named.st_ino;
}

}  // namespace

std::string this_process_owner() {
  char host[256] = "unknown host";
  gethostname(host, sizeof host - 1);
  host[sizeof host - 1] = '\0';
  return "pid " + std::to_string(getpid()) + " on " + host;
}

OutputLock::OutputLock(std::filesystem::path path, const std::string& what) : path_(std::move(path)) {
  for (;;) {
    fd_ = open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw Error(path_.string() + ": cannot create the lock file for " + what + ": " + std::strerror(errno));
    if (flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int error = errno;
      const std::string owner = read_owner(fd_);
      close(fd_);
      fd_ = -1;
      if (error == EWOULDBLOCK)
        throw Error(what + " is being written by another process (" + (owner.empty() ? "its pid not yet recorded" : owner) + ", lock " +
                    path_.string() + "): wait for it to end, or stop it");
      throw Error(path_.string() + ": cannot lock " + what + ": " + std::strerror(error));
    }
    if (is_file_at(fd_, path_)) break;
    close(fd_);  // removed by its owner between our open and flock: lock the file there now
  }
  // A name left in an unlocked file is an owner that ended without removing it (killed).
  if (std::string owner = read_owner(fd_); !owner.empty()) stale_owner_ = std::move(owner);
  const std::string text = this_process_owner() + "\n";
  if (ftruncate(fd_, 0) != 0 || pwrite(fd_, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
    const int error = errno;
    unlink(path_.c_str());
    close(fd_);
    fd_ = -1;
    throw Error(path_.string() + ": cannot write the lock file for " + what + ": " + std::strerror(error));
  }
}

OutputLock::OutputLock(OutputLock&& other) noexcept
    : path_(std::move(other.path_)), fd_(other.fd_), stale_owner_(std::move(other.stale_owner_)) {
  other.fd_ = -1;
}

OutputLock::~OutputLock() {
  if (fd_ < 0) return;
  unlink(path_.c_str());  // while still held: a process waiting on the old file sees it gone and retries
  close(fd_);
}

}  // namespace poce
