// gala::shard from an installed gala, with the <gala/...> include form: writes the
// example dataset and reads it back.
#include <cstdio>

#include <gala/shard/reader.h>
#include <gala/shard/synthetic.h>

#include "all_headers.h"

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  const std::string dir = std::string(argv[1]) + "/shard";
  auto m = gala::shard::write_example_dataset(dir);
  if (!m.is_ok()) {
    std::fprintf(stderr, "%s\n", m.status().to_string().c_str());
    return 1;
  }
  auto ds = gala::shard::Dataset::open(dir);
  if (!ds.is_ok()) {
    std::fprintf(stderr, "%s\n", ds.status().to_string().c_str());
    return 1;
  }
  std::printf("shard: %lld episodes\n", static_cast<long long>(ds.value().num_episodes()));
  return ds.value().num_episodes() > 0 ? 0 : 1;
}
