// Parquet tables read through Apache Arrow C++ (the libparquet of the pinned pyarrow
// wheel, cmake/FindGalaArrow.cmake): the columns a LeRobot dataset holds, decoded into
// numbers and strings, with errors that name the file, column and row. No Arrow type
// crosses this header.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace gala::io {

/// One decoded column of a Parquet table.
struct ParquetColumn {
  enum class Kind {
    kNumber,      ///< integer, floating point or boolean: one value per row
    kNumberList,  ///< list, large_list or fixed_size_list of numbers, the same length in every row
    kString,      ///< string or large_string
    kStringList,  ///< list of strings
    kOther,       ///< anything else (structs, images, nested lists): named, not decoded
  };
  std::string name;
  Kind kind = Kind::kOther;
  std::string type;                                    ///< Arrow's name of the type, for messages
  int64_t width = 1;                                   ///< values per row (kNumberList: the list length)
  std::vector<double> numbers;                         ///< kNumber, kNumberList: rows × width (null → NaN)
  std::vector<std::string> strings;                    ///< kString: one per row (null → "")
  std::vector<std::vector<std::string>> string_lists;  ///< kStringList: one list per row
};

/// Some rows of some columns of a Parquet file.
struct ParquetTable {
  std::string path;
  int64_t rows = 0;
  std::vector<ParquetColumn> columns;
  /// The column called `name`, or nullptr.
  const ParquetColumn* find(std::string_view name) const;
};

/// A file's top-level columns and row count, from its footer alone.
struct ParquetSchema {
  std::string path;
  int64_t rows = 0;
  std::vector<std::string> names;  ///< top-level column names, in file order
  std::vector<std::string> types;  ///< Arrow's type name of each
  bool has(std::string_view name) const;
};

/// Reads the footer. Errors: not_found (no file), invalid_argument naming the file when
/// it is not Parquet or is damaged (Arrow's own words after "cannot read Parquet: ").
Result<ParquetSchema> read_parquet_schema(const std::filesystem::path& path);

struct ParquetReadOptions {
  /// Top-level columns to read, in this order; empty: every column. A name the file
  /// lacks is an error (not_found "missing column 'x'", field x).
  std::vector<std::string> columns;
  int64_t first_row = 0;
  int64_t num_rows = -1;  ///< -1: to the end; only the row groups holding the rows are read
};

/// Reads and decodes columns. Errors name the file and column: not Parquet or damaged
/// (also a truncated file: the footer is at its end), a missing column, a number list
/// whose length changes between rows ("column 'x' has 7 values in row 3, 6 in row 0"),
/// rows outside the file.
Result<ParquetTable> read_parquet(const std::filesystem::path& path, const ParquetReadOptions& options = {});

}  // namespace gala::io
