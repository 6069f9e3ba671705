// The start-up cache: key, entry file (magic, format, key, payload, XXH64 checksum),
// the payload codec of models and clouds, and the folder rules.
#include "embodiment/startup_cache.h"

#include <elf.h>
#include <link.h>
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <type_traits>

#include "core/bytes.h"
#include "core/file.h"
#include "core/hash.h"
#include "core/log.h"
#include "embodiment/buried_cull.h"

namespace gala::embodiment {

namespace fs = std::filesystem;

namespace {

// The running program's GNU build id (changes with every rebuild, so an entry written by
// other loading or sampling code is never used), or its size and mtime without one.
int find_build_id(dl_phdr_info* info, size_t, void* out) {
  auto* id = static_cast<std::string*>(out);
  for (int i = 0; i < info->dlpi_phnum; ++i) {
    const ElfW(Phdr)& ph = info->dlpi_phdr[i];
    if (ph.p_type != PT_NOTE) continue;
    const char* p = reinterpret_cast<const char*>(info->dlpi_addr + ph.p_vaddr);
    const char* end = p + ph.p_memsz;
    while (p + sizeof(ElfW(Nhdr)) <= end) {
      const auto* n = reinterpret_cast<const ElfW(Nhdr)*>(p);
      const char* name = p + sizeof(ElfW(Nhdr));
      const char* desc = name + ((n->n_namesz + 3) & ~3u);
      if (n->n_type == NT_GNU_BUILD_ID && n->n_namesz == 4 && std::memcmp(name, "GNU", 4) == 0) {
        id->assign(desc, n->n_descsz);
        return 1;
      }
      p = desc + ((n->n_descsz + 3) & ~3u);
    }
  }
  return 1;  // only the first object (the program itself) is looked at
}

const std::string& build_identity() {
  static const std::string id = [] {
    std::string out;
    dl_iterate_phdr(find_build_id, &out);
    struct stat st {};
    if (out.empty() && ::stat("/proc/self/exe", &st) == 0)
      out = std::to_string(st.st_size) + ":" + std::to_string(st.st_mtim.tv_sec) + "." +
            std::to_string(st.st_mtim.tv_nsec);
    return out;
  }();
  return id;
}

constexpr char kMagic[8] = {'G', 'A', 'L', 'A', 'E', 'M', 'B', 'C'};
constexpr size_t kHeaderBytes = 8 + 4 + 4 + 16 + 8;  // magic, format, reserved, key, payload size
constexpr uint64_t kSeeds[2] = {0x67616c612d656d62ull, 0x73746172742d7570ull};

// appends fields to a payload
class Writer {
 public:
  explicit Writer(std::string* out) : out_(out) {}
  template <typename T>
  void put(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_->append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void bytes(const void* p, size_t n) {
    put<uint64_t>(n);
    out_->append(static_cast<const char*>(p), n);
  }
  void str(std::string_view s) { bytes(s.data(), s.size()); }
  template <typename T>
  void vec(const std::vector<T>& v) {
    bytes(v.data(), v.size() * sizeof(T));
  }
  template <typename M>
  void matrix(const M& m) {  // row-major N×3
    put<int64_t>(m.rows());
    out_->append(reinterpret_cast<const char*>(m.data()), size_t(m.size()) * sizeof(typename M::Scalar));
  }
  void iso(const Eigen::Isometry3d& T) { out_->append(reinterpret_cast<const char*>(T.data()), 16 * sizeof(double)); }

 private:
  std::string* out_;
};

// reads fields back; any read past the end (or an absurd size) sets failed()
class Reader {
 public:
  Reader(const char* p, size_t n) : p_(p), end_(p + n) {}
  bool failed() const { return failed_; }
  bool at_end() const { return p_ == end_; }
  template <typename T>
  T get() {
    T v{};
    if (take(sizeof v)) std::memcpy(&v, p_ - sizeof v, sizeof v);
    return v;
  }
  std::string_view bytes() {
    const uint64_t n = get<uint64_t>();
    if (failed_ || n > uint64_t(end_ - p_)) return fail(), std::string_view();
    p_ += n;
    return {p_ - n, size_t(n)};
  }
  std::string str() { return std::string(bytes()); }
  template <typename T>
  std::vector<T> vec() {
    const std::string_view b = bytes();
    if (b.size() % sizeof(T)) return fail(), std::vector<T>();
    std::vector<T> v(b.size() / sizeof(T));
    if (!v.empty()) std::memcpy(v.data(), b.data(), b.size());
    return v;
  }
  template <typename M>
  M matrix() {
    const int64_t rows = get<int64_t>();
    M m;
    const size_t n = size_t(std::max<int64_t>(rows, 0)) * 3 * sizeof(typename M::Scalar);
    if (rows < 0 || n > size_t(end_ - p_)) return fail(), m;
    m.resize(rows, 3);
    if (n) std::memcpy(m.data(), p_, n);
    p_ += n;
    return m;
  }
  Eigen::Isometry3d iso() {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    if (take(16 * sizeof(double))) std::memcpy(T.data(), p_ - 16 * sizeof(double), 16 * sizeof(double));
    return T;
  }

 private:
  void fail() { failed_ = true; }
  bool take(size_t n) {
    if (failed_ || n > size_t(end_ - p_)) return fail(), false;
    p_ += n;
    return true;
  }
  const char* p_;
  const char* end_;
  bool failed_ = false;
};

// the key's hash pair; every field is length-prefixed so that fields cannot run together
struct KeyHash {
  Xxh64Stream a{kSeeds[0]}, b{kSeeds[1]};
  void add(std::string_view s) {
    const uint64_t n = s.size();
    a.update(&n, sizeof n);
    b.update(&n, sizeof n);
    a.update(s);
    b.update(s);
  }
  template <typename T>
  void add_value(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    add(std::string_view(reinterpret_cast<const char*>(&v), sizeof v));
  }
};

void warn_once(std::atomic<bool>& flag, const std::string& message) {
  if (!flag.exchange(true)) log::warn("start-up cache: {}; going on without it", message);
}
std::atomic<bool> g_folder_warned{false}, g_write_warned{false};
std::atomic<int> g_hits{0}, g_misses{0}, g_rejected{0}, g_writes{0};

std::string safe_name(const std::string& name) {
  std::string out;
  for (char c : name) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') ? c : '_';
  return out.substr(0, 64);
}

void encode_link(Writer& w, const LinkInfo& l) {
  w.str(l.name);
  w.put<int32_t>(l.parent_joint);
  w.matrix(l.surface.vertices);
  w.matrix(l.surface.faces);
  w.put<uint32_t>(uint32_t(l.sources.size()));
  for (const auto& s : l.sources) w.str(s);
  w.put<uint8_t>(l.closed);
}

LinkInfo decode_link(Reader& r) {
  LinkInfo l;
  l.name = r.str();
  l.parent_joint = r.get<int32_t>();
  l.surface.vertices = r.matrix<geometry::Points3d>();
  l.surface.faces = r.matrix<geometry::Faces>();
  const uint32_t n = r.get<uint32_t>();
  for (uint32_t i = 0; i < n && !r.failed(); ++i) l.sources.push_back(r.str());
  l.closed = r.get<uint8_t>() != 0;
  return l;
}

void encode_joint(Writer& w, const JointInfo& j) {
  w.str(j.name);
  w.put<uint8_t>(uint8_t(j.type));
  w.put<int32_t>(j.parent_link);
  w.put<int32_t>(j.child_link);
  w.iso(j.T_parent_joint);
  for (int k = 0; k < 3; ++k) w.put<double>(j.axis[k]);
  w.put<uint8_t>(j.limited);
  w.put<double>(j.lower);
  w.put<double>(j.upper);
  w.put<int32_t>(j.position);
  w.put<int32_t>(j.mimic_of);
  w.put<double>(j.multiplier);
  w.put<double>(j.offset);
}

JointInfo decode_joint(Reader& r) {
  JointInfo j;
  j.name = r.str();
  j.type = JointType(r.get<uint8_t>());
  j.parent_link = r.get<int32_t>();
  j.child_link = r.get<int32_t>();
  j.T_parent_joint = r.iso();
  for (int k = 0; k < 3; ++k) j.axis[k] = r.get<double>();
  j.limited = r.get<uint8_t>() != 0;
  j.lower = r.get<double>();
  j.upper = r.get<double>();
  j.position = r.get<int32_t>();
  j.mimic_of = r.get<int32_t>();
  j.multiplier = r.get<double>();
  j.offset = r.get<double>();
  return j;
}

void encode_model(Writer& w, const KinematicModel& m) {
  w.put<uint8_t>(uint8_t(m.format()));
  w.str(m.source_path().string());
  w.str(mjcf_binary(m));
  w.put<uint32_t>(uint32_t(m.num_links()));
  for (const auto& l : m.links()) encode_link(w, l);
  w.put<uint32_t>(uint32_t(m.joints().size()));
  for (const auto& j : m.joints()) encode_joint(w, j);
  std::vector<int32_t> position_joint;
  for (int p = 0; p < m.num_positions(); ++p)
    position_joint.push_back(int32_t(&m.position_joint(p) - m.joints().data()));
  w.vec(position_joint);
}

// indices that must hold for forward() and the clouds to stay in bounds
Status check_model(const KinematicModel& m) {
  for (const auto& l : m.links())
    for (int f = 0; f < l.surface.num_faces(); ++f)
      for (int k = 0; k < 3; ++k)
        if (l.surface.faces(f, k) < 0 || l.surface.faces(f, k) >= l.surface.num_vertices())
          return data_loss("face index out of range");
  for (const auto& l : m.links())
    if (l.parent_joint < -1 || l.parent_joint >= int(m.joints().size())) return data_loss("link's joint out of range");
  // an MJCF joint of a body on the world has no parent link (MuJoCo's forward kinematics
  // does not read it); a URDF joint always has one
  const int lowest_parent = m.format() == ModelFormat::kMjcf ? -1 : 0;
  for (const auto& j : m.joints())
    if (j.parent_link < lowest_parent || j.parent_link >= m.num_links() || j.child_link < 0 ||
        j.child_link >= m.num_links() || j.position >= m.num_positions() || j.mimic_of >= m.num_positions())
      return data_loss("joint index out of range");
  return Status::ok();
}

Result<std::shared_ptr<KinematicModel>> decode_model(Reader& r) {
  const auto format = ModelFormat(r.get<uint8_t>());
  const std::string source = r.str();
  const std::string_view mjb = r.bytes();
  if (r.failed()) return data_loss("truncated model");
  std::shared_ptr<KinematicModel> model = std::make_shared<KinematicModel>();
  if (format == ModelFormat::kMjcf) {
    GALA_ASSIGN_OR_RETURN(model, mjcf_from_binary(mjb));
  }
  ModelBuilder b{*model};
  b.format() = format;
  b.source_path() = source;
  const uint32_t links = r.get<uint32_t>();
  for (uint32_t i = 0; i < links && !r.failed(); ++i) b.links().push_back(decode_link(r));
  const uint32_t joints = r.get<uint32_t>();
  for (uint32_t i = 0; i < joints && !r.failed(); ++i) b.joints().push_back(decode_joint(r));
  for (int32_t p : r.vec<int32_t>()) {
    if (p < 0 || p >= int32_t(b.joints().size())) return data_loss("position index out of range");
    b.position_joint().push_back(p);
  }
  if (r.failed()) return data_loss("truncated model");
  GALA_RETURN_IF_ERROR(check_model(*model));
  GALA_RETURN_IF_ERROR(b.finalize());
  return model;
}

}  // namespace

// EndEffectorCloud's private state, field by field
struct CloudCodec {
  static void encode(Writer& w, const EndEffectorCloud& c) {
    w.put<int32_t>(c.num_points_);
    w.put<int32_t>(c.root_link_);
    w.iso(c.T_root_common_);
    w.vec(c.part_link_);
    w.put<uint32_t>(uint32_t(c.part_names_.size()));
    for (const auto& n : c.part_names_) w.str(n);
    w.vec(c.allocation_);
    w.vec(c.offset_);
    w.vec(c.part_ids_);
    w.matrix(c.link_points_);
    w.matrix(c.pool_points_);
    w.vec(c.pool_offset_);
    w.vec(c.pool_parts_);
    w.matrix(c.candidates_);
    w.vec(c.cand_offset_);
  }

  static Result<std::shared_ptr<const EndEffectorCloud>> decode(Reader& r, const KinematicModel& model,
                                                                const CloudOptions& options) {
    std::shared_ptr<EndEffectorCloud> c(new EndEffectorCloud());
    c->options_ = options;
    c->num_points_ = r.get<int32_t>();
    c->root_link_ = r.get<int32_t>();
    c->T_root_common_ = r.iso();
    c->part_link_ = r.vec<int>();
    const uint32_t names = r.get<uint32_t>();
    for (uint32_t i = 0; i < names && !r.failed(); ++i) c->part_names_.push_back(r.str());
    c->allocation_ = r.vec<int>();
    c->offset_ = r.vec<int>();
    c->part_ids_ = r.vec<uint8_t>();
    c->link_points_ = r.matrix<geometry::Points3f>();
    c->pool_points_ = r.matrix<geometry::Points3f>();
    c->pool_offset_ = r.vec<int>();
    c->pool_parts_ = r.vec<uint8_t>();
    c->candidates_ = r.matrix<geometry::Points3f>();
    c->cand_offset_ = r.vec<int>();
    if (r.failed()) return data_loss("truncated cloud");
    GALA_RETURN_IF_ERROR(check(*c, model));
    if (options.cull_buried) {
      GALA_ASSIGN_OR_RETURN(c->culler_, BuriedPointCuller::create(model, c->part_link_));
    }
    return std::shared_ptr<const EndEffectorCloud>(std::move(c));
  }

  // sizes and indices that pose() relies on
  static Status check(const EndEffectorCloud& c, const KinematicModel& m) {
    const size_t parts = c.part_link_.size(), n = size_t(std::max(c.num_points_, 0));
    bool ok = c.num_points_ > 0 && c.root_link_ >= 0 && c.root_link_ < m.num_links() && c.part_names_.size() == parts &&
              c.allocation_.size() == parts && c.offset_.size() == parts + 1 && c.part_ids_.size() == n &&
              size_t(c.link_points_.rows()) == n && c.offset_.back() == int(n);
    for (size_t p = 0; ok && p < parts; ++p)
      ok = c.part_link_[p] >= 0 && c.part_link_[p] < m.num_links() && c.offset_[p] >= 0 &&
           c.offset_[p] + c.allocation_[p] == c.offset_[p + 1];
    for (size_t i = 0; ok && i < n; ++i) ok = c.part_ids_[i] < parts;
    if (ok && c.options_.mode == CloudMode::kFarthestPoint)
      ok = c.pool_offset_.size() == parts + 1 && c.pool_offset_.back() == int(c.pool_points_.rows()) &&
           c.pool_parts_.size() == size_t(c.pool_points_.rows()) && c.pool_points_.rows() > 0;
    if (ok && c.options_.cull_buried) {
      ok = c.cand_offset_.size() == parts + 1 && c.cand_offset_.back() == int(c.candidates_.rows());
      for (size_t p = 0; ok && p < parts; ++p)
        ok = c.cand_offset_[p] >= 0 && c.cand_offset_[p] + c.allocation_[p] <= c.cand_offset_[p + 1];
    }
    return ok ? Status::ok() : data_loss("inconsistent cloud");
  }
};

namespace {

std::vector<fs::path> unique(std::vector<fs::path> v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

// size and XXH64 of a file's bytes, read in pieces; nullopt when it cannot be read
struct FileHash {
  uint64_t size = 0, hash = 0;
};
std::optional<FileHash> hash_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  Xxh64Stream h;
  FileHash out;
  std::vector<char> buffer(1 << 20);
  while (in) {
    in.read(buffer.data(), std::streamsize(buffer.size()));
    const size_t n = size_t(in.gcount());
    h.update(buffer.data(), n);
    out.size += n;
  }
  if (in.bad()) return std::nullopt;
  out.hash = h.digest();
  return out;
}

void encode_inputs(Writer& w, const LoadInputs& inputs) {
  const std::vector<fs::path> read = unique(inputs.read), absent = unique(inputs.absent);
  w.put<uint32_t>(uint32_t(read.size()));
  for (const auto& p : read) {
    w.str(p.string());
    const std::optional<FileHash> h = hash_file(p.string());
    w.put<uint64_t>(h ? h->size : ~uint64_t(0));
    w.put<uint64_t>(h ? h->hash : 0);
  }
  w.put<uint32_t>(uint32_t(absent.size()));
  for (const auto& p : absent) w.str(p.string());
}

// whether every recorded file still has its bytes and every absent path is still absent
bool inputs_current(Reader& r) {
  std::error_code ec;
  const uint32_t read = r.get<uint32_t>();
  bool current = true;
  for (uint32_t i = 0; i < read && !r.failed(); ++i) {
    const std::string path = r.str();
    const uint64_t size = r.get<uint64_t>(), hash = r.get<uint64_t>();
    if (!current) continue;
    const uintmax_t on_disk = fs::file_size(path, ec);
    if (ec || on_disk != size) {
      current = false;
      continue;
    }
    const std::optional<FileHash> h = hash_file(path);
    current = h && h->size == size && h->hash == hash;
  }
  const uint32_t absent = r.get<uint32_t>();
  for (uint32_t i = 0; i < absent && !r.failed(); ++i) {
    const std::string path = r.str();
    if (current && fs::exists(path, ec)) current = false;
  }
  return current && !r.failed();
}

void encode_messages(Writer& w, const std::vector<LoadMessage>& messages) {
  w.put<uint32_t>(uint32_t(messages.size()));
  for (const auto& m : messages) {
    w.put<uint8_t>(uint8_t(m.level));
    w.str(m.text);
  }
}

std::vector<LoadMessage> decode_messages(Reader& r) {
  std::vector<LoadMessage> out;
  const uint32_t n = r.get<uint32_t>();
  for (uint32_t i = 0; i < n && !r.failed(); ++i) {
    LoadMessage m;
    m.level = log::Level(std::min<uint8_t>(r.get<uint8_t>(), uint8_t(log::Level::kError)));
    m.text = r.str();
    out.push_back(std::move(m));
  }
  return out;
}

// an intact entry file for `key`, mapped (nullopt: no file); only gala writes entries and
// always by rename, so a mapping never sees the file change under it
Result<std::optional<MappedFile>> read_entry(const fs::path& path, const uint64_t key[2]) {
  Result<MappedFile> file = MappedFile::open(path.string());
  if (!file.is_ok()) {
    if (file.status().code() == StatusCode::kNotFound) return std::optional<MappedFile>();
    return file.status();
  }
  const unsigned char* p = file->data();
  const size_t size = file->size();
  if (size < kHeaderBytes + 8) return data_loss("truncated");
  if (std::memcmp(p, kMagic, 8) != 0) return data_loss("not a gala start-up cache file");
  if (get_le<uint32_t>(p, 8) != kStartupCacheFormat) return data_loss("another cache format version");
  if (get_le<uint64_t>(p, 16) != key[0] || get_le<uint64_t>(p, 24) != key[1]) return data_loss("key mismatch");
  if (get_le<uint64_t>(p, 32) != size - kHeaderBytes - 8) return data_loss("truncated");
  if (xxh64(p, size - 8) != get_le<uint64_t>(p, size - 8)) return data_loss("checksum mismatch");
  return std::optional<MappedFile>(std::move(file).value());
}

}  // namespace

StartupCacheCounts startup_cache_counts() {
  return {g_hits.load(), g_misses.load(), g_rejected.load(), g_writes.load()};
}

fs::path startup_cache_folder() {
  auto env = [](const char* name) -> std::string {
    const char* v = std::getenv(name);
    return v ? v : "";
  };
  const std::string dir = env("GALA_CACHE_DIR");
  if (dir == "off") return {};
  if (!dir.empty()) return dir;
  if (const std::string xdg = env("XDG_CACHE_HOME"); !xdg.empty()) return fs::path(xdg) / "gala";
  if (const std::string home = env("HOME"); !home.empty()) return fs::path(home) / ".cache" / "gala";
  return {};
}

StartupCache::StartupCache(const EmbodimentSpec& spec, const LoadOptions& options, int num_points)
    : spec_path_(spec.spec_path), model_path_(spec.model_path), options_(options) {
  if (!options.cache) return;
  const fs::path folder = startup_cache_folder();
  if (folder.empty()) return;
  const Result<std::string> model = read_file(spec.model_path.string());
  if (!model.is_ok()) return;  // the load itself reports it
  const Result<std::string> spec_file = read_file(spec.spec_path.string());
  spec_hash_ = spec_file.is_ok() ? xxh64(*spec_file) : 0;
  model_hash_ = xxh64(*model);
  KeyHash k;
  k.add("gala embodiment start-up cache");
  k.add_value(kStartupCacheFormat);
  k.add(GALA_VERSION);
  k.add(build_identity());  // entries of another build (other loading code) never match
  k.add(spec_file.is_ok() ? *spec_file : std::string());
  k.add(*model);
  k.add(spec.name);
  k.add(spec.model_path.string());
  k.add_value(spec.model_format);
  for (const auto& d : spec.mesh_search_path) k.add(d.string());
  k.add_value(spec.geometry);
  k.add_value(spec.seed);
  k.add_value(num_points);
  for (const Side s : kSides) {
    k.add_value(spec.has_side(s));
    if (!spec.has_side(s)) continue;
    k.add(spec.side(s).root_link);
    for (const auto& l : spec.side(s).links) k.add(l);
    k.add(std::string_view(reinterpret_cast<const char*>(spec.side(s).T_root_common.data()), 16 * sizeof(double)));
  }
  k.add_value(options.repair_meshes);
  // which links get surfaces: the sides' links (above) or, with all_link_geometry, every link
  k.add(options.all_link_geometry ? "surfaces: every link" : "surfaces: the sides' links");
  k.add_value(options.cloud.mode);
  k.add_value(options.cloud.fps_oversample);
  k.add_value(options.cloud.cull_buried);
  k.add_value(options.cloud.cull_reserve);
  key_[0] = k.a.digest();
  key_[1] = k.b.digest();
  std::error_code ec;
  fs::create_directories(folder / "embodiment", ec);
  if (ec || !fs::is_directory(folder / "embodiment", ec)) {
    warn_once(g_folder_warned, "cannot create " + (folder / "embodiment").string());
    return;
  }
  entry_ = folder / "embodiment" / (safe_name(spec.name) + "-" + hex64(key_[0]) + hex64(key_[1]) + ".gemb");
}

std::optional<CachedEmbodiment> StartupCache::lookup() const {
  if (!enabled()) return std::nullopt;
  auto damaged = [&](const std::string& why) {
    log::warn("start-up cache: ignoring damaged entry {} ({}); rebuilding it", entry_.string(), why);
    ++g_rejected;
    return std::nullopt;
  };
  Result<std::optional<MappedFile>> file = read_entry(entry_, key_);
  if (!file.is_ok()) return damaged(file.status().message());
  if (!file->has_value()) {
    ++g_misses;
    return std::nullopt;
  }
  const MappedFile& f = **file;
  Reader r(reinterpret_cast<const char*>(f.data()) + kHeaderBytes, f.size() - kHeaderBytes - 8);
  const std::vector<LoadMessage> messages = decode_messages(r);
  if (r.failed()) return damaged("truncated messages");
  if (!inputs_current(r)) {  // a mesh changed: rebuilt and rewritten
    ++g_misses;
    return std::nullopt;
  }
  Result<std::shared_ptr<KinematicModel>> model = decode_model(r);
  if (!model.is_ok()) return damaged(model.status().message());
  CachedEmbodiment out;
  out.model = *model;
  for (const Side s : kSides) {
    if (!r.get<uint8_t>()) continue;
    auto cloud = CloudCodec::decode(r, **model, options_.cloud);
    if (!cloud.is_ok()) return damaged(cloud.status().message());
    out.clouds[size_t(index_of(s))] = *cloud;
  }
  if (r.failed() || !r.at_end()) return damaged("payload size mismatch");
  for (const auto& m : messages)
    if (log::level() <= m.level) log::write(m.level, m.text);
  ++g_hits;
  return out;
}

void StartupCache::begin_store(const KinematicModel& model, const LoadInputs& inputs,
                               const std::vector<LoadMessage>& messages) {
  pending_.clear();
  if (!enabled() || !inputs.complete) return;
  Writer w(&pending_);
  encode_messages(w, messages);
  encode_inputs(w, inputs);
  encode_model(w, model);
}

void StartupCache::finish_store(const std::array<std::shared_ptr<const EndEffectorCloud>, 2>& clouds) {
  if (!enabled() || pending_.empty()) return;
  // a spec or model edited while this load ran: the entry would not match its key
  const Result<std::string> spec_file = read_file(spec_path_.string()), model = read_file(model_path_.string());
  if (!model.is_ok() || xxh64(*model) != model_hash_ || (spec_file.is_ok() ? xxh64(*spec_file) : 0) != spec_hash_)
    return;
  Writer w(&pending_);
  for (const auto& c : clouds) {
    w.put<uint8_t>(c != nullptr);
    if (c) CloudCodec::encode(w, *c);
  }
  std::string file(kHeaderBytes, '\0');
  std::memcpy(file.data(), kMagic, 8);
  put_le<uint32_t>(&file, 8, kStartupCacheFormat);
  put_le<uint32_t>(&file, 12, 0);
  put_le<uint64_t>(&file, 16, key_[0]);
  put_le<uint64_t>(&file, 24, key_[1]);
  put_le<uint64_t>(&file, 32, pending_.size());
  file += pending_;
  std::string checksum(8, '\0');
  put_le<uint64_t>(&checksum, 0, xxh64(file.data(), file.size()));
  file += checksum;
  pending_.clear();
  const Status s = write_file_atomic(entry_.string(), file);
  if (!s.is_ok()) {
    warn_once(g_write_warned, "cannot write " + entry_.string() + ": " + s.to_string());
    return;
  }
  ++g_writes;
}

}  // namespace gala::embodiment
