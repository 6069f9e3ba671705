// POSIX implementations of file reads, memory maps and atomic writes.
#include "core/file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>

namespace gala {
namespace {
std::string errno_text() { return std::strerror(errno); }

Status fsync_dir(const std::string& file_path) {
  std::string dir = std::filesystem::path(file_path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return io_error("cannot open folder to sync: " + errno_text(), {.path = dir});
  ::fsync(fd);
  ::close(fd);
  return Status::ok();
}
}  // namespace

Result<std::string> read_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) {
    if (errno == ENOENT) return not_found("no such file", {.path = path});
    return io_error("cannot open: " + errno_text(), {.path = path});
  }
  std::string out;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      return io_error("read failed: " + errno_text(), {.path = path});
    }
    if (n == 0) break;
    out.append(buf, size_t(n));
  }
  ::close(fd);
  return out;
}

Status write_file_atomic(const std::string& path, std::string_view data) {
  GALA_ASSIGN_OR_RETURN(AtomicFile f, AtomicFile::create(path));
  GALA_RETURN_IF_ERROR(f.write(data));
  return f.commit();
}

MappedFile::~MappedFile() {
  if (data_ && size_ > 0) ::munmap(const_cast<unsigned char*>(data_), size_);
}
MappedFile::MappedFile(MappedFile&& o) noexcept : data_(o.data_), size_(o.size_), path_(std::move(o.path_)) {
  o.data_ = nullptr;
  o.size_ = 0;
}
MappedFile& MappedFile::operator=(MappedFile&& o) noexcept {
  if (this != &o) {
    this->~MappedFile();
    new (this) MappedFile(std::move(o));
  }
  return *this;
}

Result<MappedFile> MappedFile::open(const std::string& path, bool populate) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) {
    if (errno == ENOENT) return not_found("no such file", {.path = path});
    return io_error("cannot open: " + errno_text(), {.path = path});
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    ::close(fd);
    return io_error("cannot stat: " + errno_text(), {.path = path});
  }
  if (!S_ISREG(st.st_mode)) {  // mmap of a folder fails with a puzzling "No such device"
    ::close(fd);
    return io_error(S_ISDIR(st.st_mode) ? "is a folder, not a file" : "is not a regular file", {.path = path});
  }
  MappedFile m;
  m.path_ = path;
  m.size_ = size_t(st.st_size);
  if (m.size_ > 0) {
    void* p = ::mmap(nullptr, m.size_, PROT_READ, MAP_PRIVATE | (populate ? MAP_POPULATE : 0), fd, 0);
    if (p == MAP_FAILED) {
      ::close(fd);
      m.size_ = 0;
      return io_error("cannot map: " + errno_text(), {.path = path});
    }
    m.data_ = static_cast<const unsigned char*>(p);
  }
  ::close(fd);
  return m;
}

void MappedFile::release_pages(size_t offset, size_t size) const {
  if (!data_ || offset >= size_) return;
  size = std::min(size, size_ - offset);
  const size_t page = size_t(::sysconf(_SC_PAGESIZE));
  const size_t first = (offset + page - 1) / page * page, last = (offset + size) / page * page;
  // a read-only private file mapping: dropped pages are read back from the file
  if (last > first) ::madvise(const_cast<unsigned char*>(data_) + first, last - first, MADV_DONTNEED);
}

AtomicFile::~AtomicFile() { abandon(); }
AtomicFile::AtomicFile(AtomicFile&& o) noexcept
    : fd_(o.fd_), offset_(o.offset_), path_(std::move(o.path_)), temp_path_(std::move(o.temp_path_)) {
  o.fd_ = -1;
}
AtomicFile& AtomicFile::operator=(AtomicFile&& o) noexcept {
  if (this != &o) {
    abandon();
    fd_ = o.fd_;
    offset_ = o.offset_;
    path_ = std::move(o.path_);
    temp_path_ = std::move(o.temp_path_);
    o.fd_ = -1;
  }
  return *this;
}

Result<AtomicFile> AtomicFile::create(const std::string& path) {
  static std::atomic<uint64_t> counter{0};
  AtomicFile f;
  f.path_ = path;
  f.temp_path_ = path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1));
  f.fd_ = ::open(f.temp_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (f.fd_ < 0) return io_error("cannot create: " + errno_text(), {.path = f.temp_path_});
  return f;
}

Status AtomicFile::write(const void* data, size_t size) {
  if (fd_ < 0) return internal_error("write to a closed atomic file", {.path = path_});
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd_, p, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return io_error("write failed: " + errno_text(), {.path = temp_path_});
    }
    p += n;
    size -= size_t(n);
    offset_ += uint64_t(n);
  }
  return Status::ok();
}

Status AtomicFile::commit() {
  if (fd_ < 0) return internal_error("commit of a closed atomic file", {.path = path_});
  if (::fsync(fd_) != 0) return io_error("fsync failed: " + errno_text(), {.path = temp_path_});
  ::close(fd_);
  fd_ = -1;
  if (::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    const std::string why = errno_text();
    ::unlink(temp_path_.c_str());
    return io_error("cannot rename " + temp_path_ + ": " + why, {.path = path_});
  }
  return fsync_dir(path_);
}

void AtomicFile::abandon() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
    ::unlink(temp_path_.c_str());
  }
}

std::string temporary_path_for(const std::string& path) {
  static std::atomic<uint64_t> counter{0};
  return path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1));
}

Status publish_temporary(const std::string& temp_path, const std::string& path) {
  const int fd = ::open(temp_path.c_str(), O_RDONLY);
  if (fd < 0) return io_error("cannot open the written file: " + errno_text(), {.path = temp_path});
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  if (!synced || ::rename(temp_path.c_str(), path.c_str()) != 0) {
    const std::string why = errno_text();
    ::unlink(temp_path.c_str());
    return io_error("cannot publish " + temp_path + ": " + why, {.path = path});
  }
  return fsync_dir(path);
}

int remove_stale_temporaries(const std::string& dir, const std::string& name_prefix) {
  int removed = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (e.is_regular_file() && name.rfind(name_prefix, 0) == 0 && name.find(".tmp-") != std::string::npos) {
      std::filesystem::remove(e.path(), ec);
      ++removed;
    }
  }
  return removed;
}

}  // namespace gala
