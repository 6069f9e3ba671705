// Files: whole-file reads, read-only memory maps, and atomic writes (temporary file,
// fsync, rename) so that a reader never sees a half-written file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/status.h"

namespace gala {

/// The whole file as bytes.
Result<std::string> read_file(const std::string& path);

/// Writes `data` to `path` atomically (see AtomicFile).
Status write_file_atomic(const std::string& path, std::string_view data);

/// A read-only memory map of a whole file. Movable, not copyable.
class MappedFile {
 public:
  MappedFile() = default;
  ~MappedFile();
  MappedFile(MappedFile&& other) noexcept;
  MappedFile& operator=(MappedFile&& other) noexcept;
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  /// Maps `path` read-only; `populate` pre-faults every page (faster for a full scan).
  static Result<MappedFile> open(const std::string& path, bool populate = false);

  const unsigned char* data() const { return data_; }
  size_t size() const { return size_; }
  const std::string& path() const { return path_; }
  /// Drops this process's resident pages of bytes [offset, offset + size) (whole pages
  /// inside the range; madvise MADV_DONTNEED). The mapping stays valid: a later read
  /// faults the bytes in again from the page cache. For bounding the RSS of readers that
  /// sweep large files.
  void release_pages(size_t offset, size_t size) const;

 private:
  const unsigned char* data_ = nullptr;
  size_t size_ = 0;
  std::string path_;
};

/// Writes to `<path>.tmp-<pid>-<n>` and renames it onto `path` on commit(), after
/// fsync of the file and its folder. Destroyed uncommitted, it removes the temporary.
class AtomicFile {
 public:
  AtomicFile() = default;
  ~AtomicFile();
  AtomicFile(AtomicFile&& other) noexcept;
  AtomicFile& operator=(AtomicFile&& other) noexcept;
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  static Result<AtomicFile> create(const std::string& path);

  Status write(const void* data, size_t size);
  Status write(std::string_view s) { return write(s.data(), s.size()); }
  /// Bytes written so far.
  uint64_t offset() const { return offset_; }
  /// fsync, rename onto the final path, fsync the folder.
  Status commit();
  /// Removes the temporary file; nothing appears at the final path.
  void abandon();

  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_path_; }

 private:
  int fd_ = -1;
  uint64_t offset_ = 0;
  std::string path_;
  std::string temp_path_;
};

/// For files written by other libraries (HDF5): a temporary name beside `path` for them
/// to write, and publish_temporary() to fsync it and rename it onto `path` (removing it
/// on failure), with the same guarantees as AtomicFile.
std::string temporary_path_for(const std::string& path);
Status publish_temporary(const std::string& temp_path, const std::string& path);

/// Removes leftover `*.tmp-*` files of killed writers in `dir` whose names start with
/// `name_prefix` ("" = every one); returns how many. Only the sole writer of those names
/// may call it: a live writer's temporary would go too (concurrent batch jobs therefore
/// each clean only the names of their own groups).
int remove_stale_temporaries(const std::string& dir, const std::string& name_prefix = "");

}  // namespace gala
