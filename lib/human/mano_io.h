// Reading and writing the gala MANO model file (HDF5, layout in docs/formats/mano-model.md),
// which scripts/mano_pkl_to_h5.py writes from the official MANO pickles.
#pragma once

#include <string>

#include "human/mano_model.h"

namespace gala::human {

inline constexpr const char* kManoFileFormat = "gala-mano-model";
inline constexpr int kManoFileVersionMin = 1;
inline constexpr int kManoFileVersionMax = 1;

/// What the file says about itself besides the arrays.
struct ManoFileInfo {
  Side side = Side::kRight;
  int version = 1;
  std::string source;              ///< e.g. "MANO_RIGHT.pkl" or "synthetic"
  std::string left_shapedirs_fix;  ///< "applied", "not-needed", "unchecked" (left models)
};

/// Reads the arrays and attributes of a model file. Errors: io_error (cannot open, not
/// HDF5), invalid_argument (not a gala MANO model, unsupported version, missing dataset,
/// wrong shape), each naming the path and the field.
Result<ManoArrays> read_mano_arrays(const std::string& path, ManoFileInfo* info = nullptr);

/// Reads and builds a model (ManoModel::create). A left model whose shapedirs were never
/// checked against the right model is loaded with a warning; use load_mano_pair to check.
Result<ManoModel> load_mano_model(const std::string& path, const ManoModelOptions& options = {},
                                  ManoModelReport* report = nullptr);

/// Both hands; the left shapedirs defect is detected against the right model, fixed and
/// reported (report->left_shapedirs_fixed).
struct ManoPair {
  ManoModel left;
  ManoModel right;
};
Result<ManoPair> load_mano_pair(const std::string& right_path, const std::string& left_path,
                                const ManoModelOptions& options = {}, ManoModelReport* report = nullptr);

/// Writes `arrays` in the gala MANO layout (float64 arrays, int32 faces and parents).
/// Errors: io_error naming the path.
Status save_mano_arrays(const ManoArrays& arrays, const ManoFileInfo& info, const std::string& path);

}  // namespace gala::human
