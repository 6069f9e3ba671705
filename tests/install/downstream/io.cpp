// gala::io from an installed gala: exports a frame of the example dataset to PLY and
// reads it back (PCL, linked privately by the library).
#include <cstdio>

#include "all_headers.h"
#include "shard/synthetic.h"

namespace {
int fail(const gala::Status& s) {
  std::fprintf(stderr, "%s\n", s.to_string().c_str());
  return 1;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  const std::string dir = std::string(argv[1]) + "/io";
  auto m = gala::shard::write_example_dataset(dir);
  if (!m.is_ok()) return fail(m.status());
  auto ds = gala::shard::Dataset::open(dir);
  if (!ds.is_ok()) return fail(ds.status());
  auto ep = ds.value().episode(0);
  if (!ep.is_ok()) return fail(ep.status());
  const std::string ply = dir + "/frame0.ply";
  if (auto s = gala::io::export_frame_clouds(ep.value(), 0, ply); !s.is_ok()) return fail(s);
  auto n = gala::io::count_cloud_points(ply);
  if (!n.is_ok()) return fail(n.status());
  std::printf("io: %lld points in %s\n", static_cast<long long>(n.value()), ply.c_str());
  return n.value() > 0 ? 0 : 1;
}
