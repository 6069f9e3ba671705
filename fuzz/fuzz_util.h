// Shared pieces of the fuzz harnesses (fuzz/README.md): each harness defines init(),
// write_seeds() and run_one(); libfuzzer_entry.cpp turns them into a libFuzzer target and
// replay_main.cpp into a short deterministic pass for the ordinary test suite.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/file.h"
#include "core/status.h"

namespace gala::fuzz {

// ---- defined by each harness ----------------------------------------------------------
/// Once per process, before any input (load models, copy fixtures into scratch()).
void init();
/// Writes the seed corpus into `dir` (created), from the library's own writers.
void write_seeds(const std::filesystem::path& dir);
/// One input: must return (errors are values), never crash, hang or leak.
void run_one(const uint8_t* data, size_t size);

// ---- helpers --------------------------------------------------------------------------
/// This process's scratch folder (under /dev/shm when it exists), removed at exit.
const std::filesystem::path& scratch();
/// Writes `size` bytes to scratch()/name; returns the path.
std::string write_scratch(const std::string& name, const uint8_t* data, size_t size);
/// Writes one seed file.
void write_seed(const std::filesystem::path& dir, const std::string& name, std::string_view bytes);
/// The repository root (for the shipped embodiments and example configs).
std::filesystem::path source_dir();

/// A numeric dataset for write_h5: shape and values (stored as float64, or int64).
struct H5Data {
  std::vector<uint64_t> shape;
  std::vector<double> values;
  bool integer = false;
};
/// Writes an HDF5 file of datasets (paths with '/' create groups) and string root attributes.
void write_h5(const std::filesystem::path& path, const std::map<std::string, H5Data>& datasets,
              const std::map<std::string, std::string>& string_attributes = {});

}  // namespace gala::fuzz
