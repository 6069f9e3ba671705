// Parquet through Arrow C++: open, pick columns and row groups, decode into numbers and
// strings. Arrow reports errors as arrow::Status and, from deep inside a damaged file,
// as parquet::ParquetException: both become gala Status values naming the file.
#include "io/lerobot_parquet.h"

#include <arrow/api.h>
#include <arrow/io/file.h>
#include <fmt/format.h>
#include <parquet/arrow/reader.h>
#include <parquet/arrow/schema.h>
#include <parquet/exception.h>
#include <parquet/file_reader.h>
#include <parquet/metadata.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

namespace gala::io {

namespace fs = std::filesystem;

const ParquetColumn* ParquetTable::find(std::string_view name) const {
  for (const auto& c : columns)
    if (c.name == name) return &c;
  return nullptr;
}

bool ParquetSchema::has(std::string_view name) const {
  return std::find(names.begin(), names.end(), name) != names.end();
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Status parquet_error(const std::string& what, const std::string& path) {
  return invalid_argument("cannot read Parquet: " + what, {.path = path});
}

/// The opened file and its Arrow reader.
Result<std::unique_ptr<parquet::arrow::FileReader>> open_reader(const fs::path& file) {
  const std::string p = file.string();
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return not_found("Parquet file not found", {.path = p});
  try {
    auto in = arrow::io::ReadableFile::Open(p);
    if (!in.ok()) return parquet_error(in.status().message(), p);
    auto reader = parquet::arrow::OpenFile(*in, arrow::default_memory_pool());
    if (!reader.ok()) return parquet_error(reader.status().message(), p);
    return std::move(reader).ValueUnsafe();
  } catch (const std::exception& e) {
    return parquet_error(e.what(), p);
  }
}

bool numeric_type(arrow::Type::type t) {
  switch (t) {
    case arrow::Type::BOOL:
    case arrow::Type::INT8:
    case arrow::Type::INT16:
    case arrow::Type::INT32:
    case arrow::Type::INT64:
    case arrow::Type::UINT8:
    case arrow::Type::UINT16:
    case arrow::Type::UINT32:
    case arrow::Type::UINT64:
    case arrow::Type::FLOAT:
    case arrow::Type::DOUBLE:
      return true;
    default:
      return false;
  }
}

bool string_type(arrow::Type::type t) { return t == arrow::Type::STRING || t == arrow::Type::LARGE_STRING; }

bool list_type(arrow::Type::type t) {
  return t == arrow::Type::LIST || t == arrow::Type::LARGE_LIST || t == arrow::Type::FIXED_SIZE_LIST;
}

ParquetColumn::Kind kind_of(const arrow::DataType& type) {
  if (numeric_type(type.id())) return ParquetColumn::Kind::kNumber;
  if (string_type(type.id())) return ParquetColumn::Kind::kString;
  if (list_type(type.id())) {
    const auto& item = *static_cast<const arrow::BaseListType&>(type).value_type();
    if (numeric_type(item.id())) return ParquetColumn::Kind::kNumberList;
    if (string_type(item.id())) return ParquetColumn::Kind::kStringList;
  }
  return ParquetColumn::Kind::kOther;
}

template <typename ArrayT>
void copy_numbers(const arrow::Array& a, int64_t begin, int64_t count, double* out) {
  const auto& typed = static_cast<const ArrayT&>(a);
  for (int64_t i = 0; i < count; ++i)
    out[i] = typed.IsNull(begin + i) ? kNaN : static_cast<double>(typed.Value(begin + i));
}

/// Values [begin, begin + count) of a numeric array as doubles (nulls as NaN).
void numbers_of(const arrow::Array& a, int64_t begin, int64_t count, double* out) {
  switch (a.type_id()) {
    case arrow::Type::BOOL:
      return copy_numbers<arrow::BooleanArray>(a, begin, count, out);
    case arrow::Type::INT8:
      return copy_numbers<arrow::Int8Array>(a, begin, count, out);
    case arrow::Type::INT16:
      return copy_numbers<arrow::Int16Array>(a, begin, count, out);
    case arrow::Type::INT32:
      return copy_numbers<arrow::Int32Array>(a, begin, count, out);
    case arrow::Type::INT64:
      return copy_numbers<arrow::Int64Array>(a, begin, count, out);
    case arrow::Type::UINT8:
      return copy_numbers<arrow::UInt8Array>(a, begin, count, out);
    case arrow::Type::UINT16:
      return copy_numbers<arrow::UInt16Array>(a, begin, count, out);
    case arrow::Type::UINT32:
      return copy_numbers<arrow::UInt32Array>(a, begin, count, out);
    case arrow::Type::UINT64:
      return copy_numbers<arrow::UInt64Array>(a, begin, count, out);
    case arrow::Type::FLOAT:
      return copy_numbers<arrow::FloatArray>(a, begin, count, out);
    case arrow::Type::DOUBLE:
      return copy_numbers<arrow::DoubleArray>(a, begin, count, out);
    default:
      std::fill(out, out + count, kNaN);
  }
}

std::string string_at(const arrow::Array& a, int64_t i) {
  if (a.IsNull(i)) return {};
  if (a.type_id() == arrow::Type::LARGE_STRING) return static_cast<const arrow::LargeStringArray&>(a).GetString(i);
  return static_cast<const arrow::StringArray&>(a).GetString(i);
}

/// Offset and length of list row i (any of the three list layouts).
std::pair<int64_t, int64_t> list_row(const arrow::Array& a, int64_t i) {
  switch (a.type_id()) {
    case arrow::Type::LIST: {
      const auto& l = static_cast<const arrow::ListArray&>(a);
      return {l.value_offset(i), l.value_length(i)};
    }
    case arrow::Type::LARGE_LIST: {
      const auto& l = static_cast<const arrow::LargeListArray&>(a);
      return {l.value_offset(i), l.value_length(i)};
    }
    default: {
      const auto& l = static_cast<const arrow::FixedSizeListArray&>(a);
      return {l.value_offset(i), l.value_length(i)};
    }
  }
}

const arrow::Array& list_values(const arrow::Array& a) {
  if (a.type_id() == arrow::Type::LIST) return *static_cast<const arrow::ListArray&>(a).values();
  if (a.type_id() == arrow::Type::LARGE_LIST) return *static_cast<const arrow::LargeListArray&>(a).values();
  return *static_cast<const arrow::FixedSizeListArray&>(a).values();
}

/// Decodes one column (all chunks) into `c`; `first_row` numbers rows in messages.
Status decode(const arrow::ChunkedArray& data, int64_t first_row, const std::string& path, ParquetColumn& c) {
  const int64_t rows = data.length();
  int64_t row = 0;  // rows decoded so far
  int64_t width_row = -1;
  for (const auto& chunk : data.chunks()) {
    const arrow::Array& a = *chunk;
    switch (c.kind) {
      case ParquetColumn::Kind::kNumber:
        c.numbers.resize(size_t(rows));
        numbers_of(a, 0, a.length(), c.numbers.data() + row);
        break;
      case ParquetColumn::Kind::kString:
        for (int64_t i = 0; i < a.length(); ++i) c.strings.push_back(string_at(a, i));
        break;
      case ParquetColumn::Kind::kStringList:
        for (int64_t i = 0; i < a.length(); ++i) {
          std::vector<std::string> l;
          if (!a.IsNull(i)) {
            const auto [at, n] = list_row(a, i);
            for (int64_t k = 0; k < n; ++k) l.push_back(string_at(list_values(a), at + k));
          }
          c.string_lists.push_back(std::move(l));
        }
        break;
      case ParquetColumn::Kind::kNumberList:
        for (int64_t i = 0; i < a.length(); ++i) {
          if (a.IsNull(i)) {
            if (width_row < 0) return invalid_argument(fmt::format("column '{}' is null in row {}", c.name,
                                                                   first_row + row + i),
                                                       {.path = path, .field = c.name});
            c.numbers.insert(c.numbers.end(), size_t(c.width), kNaN);
            continue;
          }
          const auto [at, n] = list_row(a, i);
          if (width_row < 0) {
            c.width = n;
            width_row = first_row + row + i;
            c.numbers.reserve(size_t(rows * n));
          } else if (n != c.width) {
            return invalid_argument(fmt::format("column '{}' has {} values in row {}, {} in row {}", c.name, n,
                                                first_row + row + i, c.width, width_row),
                                    {.path = path, .field = c.name});
          }
          const size_t end = c.numbers.size();
          c.numbers.resize(end + size_t(n));
          numbers_of(list_values(a), at, n, c.numbers.data() + end);
        }
        break;
      case ParquetColumn::Kind::kOther:
        break;
    }
    row += a.length();
  }
  return Status::ok();
}

/// The leaf column indices of top-level field `i` (what the Arrow reader selects by).
void leaves_of(const parquet::arrow::SchemaField& f, std::vector<int>* out) {
  if (f.is_leaf()) out->push_back(f.column_index);
  for (const auto& child : f.children) leaves_of(child, out);
}

}  // namespace

Result<ParquetSchema> read_parquet_schema(const fs::path& file) {
  GALA_ASSIGN_OR_RETURN(auto reader, open_reader(file));
  ParquetSchema s;
  s.path = file.string();
  try {
    std::shared_ptr<arrow::Schema> schema;
    if (auto st = reader->GetSchema(&schema); !st.ok()) return parquet_error(st.message(), s.path);
    s.rows = reader->parquet_reader()->metadata()->num_rows();
    for (const auto& f : schema->fields()) {
      s.names.push_back(f->name());
      s.types.push_back(f->type()->ToString());
    }
  } catch (const std::exception& e) {
    return parquet_error(e.what(), s.path);
  }
  return s;
}

Result<ParquetTable> read_parquet(const fs::path& file, const ParquetReadOptions& o) {
  GALA_ASSIGN_OR_RETURN(auto reader, open_reader(file));
  const std::string p = file.string();
  ParquetTable t;
  t.path = p;
  try {
    std::shared_ptr<arrow::Schema> schema;
    if (auto st = reader->GetSchema(&schema); !st.ok()) return parquet_error(st.message(), p);
    const auto& fields = reader->manifest().schema_fields;
    // the top-level fields wanted, in the order asked
    std::vector<int> top;
    if (o.columns.empty()) {
      for (int i = 0; i < schema->num_fields(); ++i) top.push_back(i);
    } else {
      for (const auto& name : o.columns) {
        const int i = schema->GetFieldIndex(name);
        if (i < 0) return not_found("missing column '" + name + "'", {.path = p, .field = name});
        top.push_back(i);
      }
    }
    // row groups holding rows [first, first + n)
    const auto meta = reader->parquet_reader()->metadata();
    const int64_t total = meta->num_rows();
    const int64_t first = o.first_row, n = o.num_rows < 0 ? total - first : o.num_rows;
    if (first < 0 || n < 0 || first + n > total)
      return invalid_argument(fmt::format("rows [{}, {}) are outside the file's {} rows", first, first + n, total),
                              {.path = p});
    std::vector<int> groups;
    int64_t group_start = 0, read_start = -1;
    for (int g = 0; g < meta->num_row_groups(); ++g) {
      const int64_t rows = meta->RowGroup(g)->num_rows();
      if (group_start < first + n && group_start + rows > first) {
        groups.push_back(g);
        if (read_start < 0) read_start = group_start;
      }
      group_start += rows;
    }
    t.rows = n;
    std::vector<std::shared_ptr<arrow::ChunkedArray>> data(top.size());
    if (n > 0) {
      std::vector<int> leaves;
      for (int i : top) leaves_of(fields[size_t(i)], &leaves);
      auto table = reader->ReadRowGroups(groups, leaves);
      if (!table.ok()) return parquet_error(table.status().message(), p);
      const std::shared_ptr<arrow::Table> rows = (*table)->Slice(first - read_start, n);
      for (size_t k = 0; k < top.size(); ++k) {
        data[k] = rows->GetColumnByName(schema->field(top[k])->name());
        if (!data[k]) return internal_error("column not in the table read", {.path = p});
      }
    }
    for (size_t k = 0; k < top.size(); ++k) {
      const auto& field = schema->field(top[k]);
      ParquetColumn c;
      c.name = field->name();
      c.type = field->type()->ToString();
      c.kind = kind_of(*field->type());
      if (data[k]) GALA_RETURN_IF_ERROR(decode(*data[k], first, p, c));
      if (c.kind == ParquetColumn::Kind::kNumberList && n == 0) c.width = 0;
      t.columns.push_back(std::move(c));
    }
  } catch (const std::exception& e) {
    return parquet_error(e.what(), p);
  }
  return t;
}

}  // namespace gala::io
