// gala::check from an installed gala: writes the example dataset and checks it.
#include <cstdio>

#include "all_headers.h"
#include "shard/synthetic.h"

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  const std::string dir = std::string(argv[1]) + "/check";
  auto m = gala::shard::write_example_dataset(dir);
  if (!m.is_ok()) {
    std::fprintf(stderr, "%s\n", m.status().to_string().c_str());
    return 1;
  }
  const auto report = gala::check::check_path(dir);
  std::printf("check: %s", report.to_text().c_str());
  return report.errors() == 0 ? 0 : 1;
}
