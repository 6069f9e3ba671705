// Writes real LeRobot datasets for the tests: meta/info.json, episodes and tasks (v2.1:
// JSON lines; v3.0: Parquet), data Parquet files through Arrow C++ (v3.0: several
// episodes per file, small row groups), and MP4s through OpenCV whose frame of episode e
// at step f has the flat colour frame_colour(e, f) (v3.0: episodes concatenated).
#pragma once

#include <arrow/api.h>
#include <arrow/io/file.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <parquet/arrow/writer.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace gala::test_support {

struct LrEpisode {
  int64_t index = 0;
  int frames = 10;
  std::string task;
  int64_t task_index = 0;
};

struct LrSpec {
  std::string version = "v2.1";  ///< "v2.1" or "v3.0"
  double fps = 20;
  int state_dims = 5, action_dims = 5;
  std::vector<std::string> state_names, action_names;  ///< info.json names (empty: none)
  std::function<double(int64_t episode, int frame, int i)> state, action;
  std::vector<LrEpisode> episodes;
  int episodes_per_file = 2;  ///< v3.0
  int row_group = 4;          ///< rows per Parquet row group
  bool video = false;
  std::string video_key = "observation.images.ego_view";
  int video_w = 64, video_h = 48;
  std::string modality;  ///< meta/modality.json text (empty: none)
};

/// The flat BGR colour of episode e's frame f in the videos: steps of 12 levels, so that
/// a frame decodes nearer its own colour than any other frame's (codec error ≤ 5).
inline cv::Scalar frame_colour(int64_t e, int f) {
  return cv::Scalar(20 + 12 * (f % 18), 20 + 12 * ((f / 18) % 18), 20 + 60 * (e % 4));
}

namespace lr_detail {

inline void check(const arrow::Status& s) {
  if (!s.ok()) throw std::runtime_error(s.ToString());
}

template <typename T>
T take(arrow::Result<T> r) {
  if (!r.ok()) throw std::runtime_error(r.status().ToString());
  return std::move(r).ValueUnsafe();
}

inline std::shared_ptr<arrow::Array> float_lists(const std::vector<std::vector<double>>& rows, bool fixed, int width) {
  auto values = std::make_shared<arrow::FloatBuilder>();
  std::shared_ptr<arrow::ArrayBuilder> b;
  if (fixed) {
    auto fb = std::make_shared<arrow::FixedSizeListBuilder>(arrow::default_memory_pool(), values, width);
    for (const auto& r : rows) {
      check(fb->Append());
      for (double v : r) check(values->Append(float(v)));
    }
    b = fb;
  } else {
    auto lb = std::make_shared<arrow::ListBuilder>(arrow::default_memory_pool(), values);
    for (const auto& r : rows) {
      check(lb->Append());
      for (double v : r) check(values->Append(float(v)));
    }
    b = lb;
  }
  return take(b->Finish());
}

template <typename Builder, typename T>
std::shared_ptr<arrow::Array> scalars(const std::vector<T>& v) {
  Builder b;
  for (const auto& x : v) check(b.Append(x));
  return take(b.Finish());
}

inline std::shared_ptr<arrow::Array> string_lists(const std::vector<std::vector<std::string>>& rows) {
  auto values = std::make_shared<arrow::StringBuilder>();
  arrow::ListBuilder b(arrow::default_memory_pool(), values);
  for (const auto& r : rows) {
    check(b.Append());
    for (const auto& s : r) check(values->Append(s));
  }
  return take(b.Finish());
}

using Columns = std::vector<std::pair<std::string, std::shared_ptr<arrow::Array>>>;

inline void write_parquet(const std::filesystem::path& file, const Columns& cols, int64_t row_group) {
  std::filesystem::create_directories(file.parent_path());
  std::vector<std::shared_ptr<arrow::Field>> fields;
  std::vector<std::shared_ptr<arrow::Array>> arrays;
  for (const auto& [name, a] : cols) {
    fields.push_back(arrow::field(name, a->type()));
    arrays.push_back(a);
  }
  auto table = arrow::Table::Make(arrow::schema(fields), arrays);
  auto out = take(arrow::io::FileOutputStream::Open(file.string()));
  check(parquet::arrow::WriteTable(*table, arrow::default_memory_pool(), out, row_group));
  check(out->Close());
}

/// The data columns of some episodes, rows in order; `global` is the index of the first row.
inline Columns data_columns(const LrSpec& s, const std::vector<LrEpisode>& eps, int64_t global) {
  std::vector<std::vector<double>> state, action;
  std::vector<float> ts;
  std::vector<int64_t> frame, episode, index, task;
  std::vector<bool> done;
  for (const auto& e : eps)
    for (int f = 0; f < e.frames; ++f) {
      std::vector<double> st(size_t(s.state_dims)), ac(size_t(s.action_dims));
      for (int i = 0; i < s.state_dims; ++i) st[size_t(i)] = s.state(e.index, f, i);
      for (int i = 0; i < s.action_dims; ++i) ac[size_t(i)] = s.action(e.index, f, i);
      state.push_back(st);
      action.push_back(ac);
      ts.push_back(float(f / s.fps));
      frame.push_back(f);
      episode.push_back(e.index);
      index.push_back(global++);
      task.push_back(e.task_index);
      done.push_back(f + 1 == e.frames);
    }
  return {{"observation.state", float_lists(state, false, s.state_dims)},
          {"action", float_lists(action, true, s.action_dims)},
          {"timestamp", scalars<arrow::FloatBuilder>(ts)},
          {"frame_index", scalars<arrow::Int64Builder>(frame)},
          {"episode_index", scalars<arrow::Int64Builder>(episode)},
          {"index", scalars<arrow::Int64Builder>(index)},
          {"task_index", scalars<arrow::Int64Builder>(task)},
          {"next.done", scalars<arrow::BooleanBuilder>(done)}};
}

inline void write_video(const std::filesystem::path& file, const LrSpec& s, const std::vector<LrEpisode>& eps) {
  std::filesystem::create_directories(file.parent_path());
  cv::VideoWriter w(file.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), s.fps,
                    cv::Size(s.video_w, s.video_h));
  if (!w.isOpened()) throw std::runtime_error("cannot write " + file.string());
  for (const auto& e : eps)
    for (int f = 0; f < e.frames; ++f) w.write(cv::Mat(s.video_h, s.video_w, CV_8UC3, frame_colour(e.index, f)));
}

inline nlohmann::json info_json(const LrSpec& s) {
  using nlohmann::json;
  auto vec = [](int dims, const std::vector<std::string>& names) {
    json f = {{"dtype", "float32"}, {"shape", {dims}}};
    f["names"] = names.empty() ? json(nullptr) : json(names);
    return f;
  };
  json features = {{"observation.state", vec(s.state_dims, s.state_names)},
                   {"action", vec(s.action_dims, s.action_names)},
                   {"timestamp", {{"dtype", "float32"}, {"shape", {1}}, {"names", nullptr}}},
                   {"frame_index", {{"dtype", "int64"}, {"shape", {1}}, {"names", nullptr}}},
                   {"episode_index", {{"dtype", "int64"}, {"shape", {1}}, {"names", nullptr}}},
                   {"index", {{"dtype", "int64"}, {"shape", {1}}, {"names", nullptr}}},
                   {"task_index", {{"dtype", "int64"}, {"shape", {1}}, {"names", nullptr}}},
                   {"next.done", {{"dtype", "bool"}, {"shape", {1}}, {"names", nullptr}}}};
  if (s.video)
    features[s.video_key] = {{"dtype", "video"},
                             {"shape", {s.video_h, s.video_w, 3}},
                             {"names", {"height", "width", "channel"}},
                             {"info", {{"video.fps", s.fps}, {"video.codec", "mp4v"}}}};
  int64_t frames = 0;
  for (const auto& e : s.episodes) frames += e.frames;
  const bool v3 = s.version == "v3.0";
  json j = {{"codebase_version", s.version},
            {"robot_type", "toy"},
            {"total_episodes", s.episodes.size()},
            {"total_frames", frames},
            {"chunks_size", 1000},
            {"fps", s.fps},
            {"data_path", v3 ? "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
                             : "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"},
            {"features", features}};
  j["video_path"] = !s.video ? json(nullptr)
                    : v3     ? json("videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4")
                             : json("videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4");
  return j;
}

}  // namespace lr_detail

/// The data file of episode `e` of a v2.1 dataset written by write_lerobot.
inline std::filesystem::path lr_v21_data_file(const std::filesystem::path& root, int64_t e) {
  return root / "data" / "chunk-000" / fmt::format("episode_{:06d}.parquet", e);
}

/// Writes the dataset into `root` (created); returns root.
inline std::filesystem::path write_lerobot(const std::filesystem::path& root, const LrSpec& s) {
  namespace fs = std::filesystem;
  using namespace lr_detail;
  fs::create_directories(root / "meta");
  std::ofstream(root / "meta" / "info.json") << info_json(s).dump(2);
  if (!s.modality.empty()) std::ofstream(root / "meta" / "modality.json") << s.modality;
  // the tasks, by index
  std::vector<std::pair<int64_t, std::string>> tasks;
  for (const auto& e : s.episodes)
    if (std::none_of(tasks.begin(), tasks.end(), [&](const auto& t) { return t.first == e.task_index; }))
      tasks.push_back({e.task_index, e.task});
  int64_t global = 0;
  if (s.version != "v3.0") {
    std::ofstream eps(root / "meta" / "episodes.jsonl"), tl(root / "meta" / "tasks.jsonl");
    for (const auto& [i, t] : tasks) tl << nlohmann::json{{"task_index", i}, {"task", t}}.dump() << "\n";
    for (const auto& e : s.episodes) {
      eps << nlohmann::json{{"episode_index", e.index}, {"tasks", {e.task}}, {"length", e.frames}}.dump() << "\n";
      write_parquet(lr_v21_data_file(root, e.index), data_columns(s, {e}, global), s.row_group);
      if (s.video)
        write_video(root / "videos" / "chunk-000" / s.video_key / fmt::format("episode_{:06d}.mp4", e.index), s, {e});
      global += e.frames;
    }
    return root;
  }
  // v3.0: episodes_per_file episodes per data file and per video file
  std::vector<int64_t> ep_index, length, chunk, file, from, to, vchunk, vfile;
  std::vector<double> vfrom, vto;
  std::vector<std::vector<std::string>> ep_tasks;
  std::vector<std::vector<double>> stats;
  for (size_t first = 0; first < s.episodes.size(); first += size_t(s.episodes_per_file)) {
    const int64_t fidx = int64_t(first) / s.episodes_per_file;
    std::vector<LrEpisode> group(s.episodes.begin() + long(first),
                                 s.episodes.begin() + long(std::min(s.episodes.size(), first + s.episodes_per_file)));
    write_parquet(root / "data" / "chunk-000" / fmt::format("file-{:03d}.parquet", fidx),
                  data_columns(s, group, global), s.row_group);
    if (s.video)
      write_video(root / "videos" / s.video_key / "chunk-000" / fmt::format("file-{:03d}.mp4", fidx), s, group);
    double t = 0;
    for (const auto& e : group) {
      ep_index.push_back(e.index);
      length.push_back(e.frames);
      chunk.push_back(0);
      file.push_back(fidx);
      from.push_back(global);
      to.push_back(global + e.frames);
      vchunk.push_back(0);
      vfile.push_back(fidx);
      vfrom.push_back(t);
      vto.push_back(t + e.frames / s.fps);
      ep_tasks.push_back({e.task});
      stats.push_back(std::vector<double>(size_t(s.state_dims), 0.5));
      t += e.frames / s.fps;
      global += e.frames;
    }
  }
  Columns meta = {{"episode_index", scalars<arrow::Int64Builder>(ep_index)},
                  {"tasks", string_lists(ep_tasks)},
                  {"length", scalars<arrow::Int64Builder>(length)},
                  {"data/chunk_index", scalars<arrow::Int64Builder>(chunk)},
                  {"data/file_index", scalars<arrow::Int64Builder>(file)},
                  {"dataset_from_index", scalars<arrow::Int64Builder>(from)},
                  {"dataset_to_index", scalars<arrow::Int64Builder>(to)}};
  if (s.video) {
    const std::string pre = "videos/" + s.video_key + "/";
    meta.push_back({pre + "chunk_index", scalars<arrow::Int64Builder>(vchunk)});
    meta.push_back({pre + "file_index", scalars<arrow::Int64Builder>(vfile)});
    meta.push_back({pre + "from_timestamp", scalars<arrow::DoubleBuilder>(vfrom)});
    meta.push_back({pre + "to_timestamp", scalars<arrow::DoubleBuilder>(vto)});
  }
  {
    // a statistics column as LeRobot writes them (ignored by the reader)
    auto values = std::make_shared<arrow::DoubleBuilder>();
    arrow::ListBuilder b(arrow::default_memory_pool(), values);
    for (const auto& r : stats) {
      check(b.Append());
      for (double v : r) check(values->Append(v));
    }
    meta.push_back({"stats/observation.state/mean", take(b.Finish())});
  }
  write_parquet(root / "meta" / "episodes" / "chunk-000" / "file-000.parquet", meta, 1000);
  // tasks.parquet as pandas writes a frame indexed by the task text
  std::vector<int64_t> ti;
  std::vector<std::string> tt;
  for (const auto& [i, t] : tasks) {
    ti.push_back(i);
    tt.push_back(t);
  }
  write_parquet(root / "meta" / "tasks.parquet",
                {{"task_index", scalars<arrow::Int64Builder>(ti)}, {"__index_level_0__", scalars<arrow::StringBuilder>(tt)}},
                1000);
  return root;
}

}  // namespace gala::test_support
