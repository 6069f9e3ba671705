// A downstream program built against an installed gala (find_package(gala)): writes the
// example dataset and checks it, through the installed headers and libraries only.
#include <cstdio>

#include "check/check.h"
#include "shard/synthetic.h"

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  auto m = gala::shard::write_example_dataset(argv[1]);
  if (!m.is_ok()) {
    std::fprintf(stderr, "%s\n", m.status().to_string().c_str());
    return 1;
  }
  const auto report = gala::check::check_path(argv[1]);
  std::printf("%s", report.to_text().c_str());
  return report.errors() == 0 ? 0 : 1;
}
