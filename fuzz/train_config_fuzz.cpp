// Fuzzes training configurations: YAML text → JSON → schema and semantic checks
// (train/config.h; torch-free). Seeds: the example configurations.
#include "fuzz_util.h"
#include "train/config.h"

namespace gala::fuzz {

void init() {}

void write_seeds(const std::filesystem::path& dir) {
  for (const char* f : {"examples/train_tiny.yaml"}) {
    auto text = read_file((source_dir() / f).string());
    if (text.is_ok()) write_seed(dir, std::filesystem::path(f).filename().string(), *text);
  }
  write_seed(dir, "minimal.yaml", "data:\n  dataset: /nonexistent\nmodel:\n  uemr: true\ntrain:\n  steps: 3\n");
}

void run_one(const uint8_t* data, size_t size) {
  auto doc = train::yaml_to_json(std::string(reinterpret_cast<const char*>(data), size), "config.yaml");
  if (doc.is_ok()) (void)train::config_from_json(*doc, "config.yaml");
}

}  // namespace gala::fuzz
