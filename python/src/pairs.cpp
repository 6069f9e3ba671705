// gala._gala.PairSampler (gala-train's start–goal pairs, drawn from a gala-train
// configuration exactly as gala-train draws them), pair files and latent-code sidecars.
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <fmt/format.h>

#include "common.h"
#include "pairs/latent_codes.h"
#include "pairs/loader.h"
#include "pairs/pair_file.h"
#include "pairs/sampler.h"
#include "shard/reader.h"
#include "train/config.h"

namespace gala::py {
namespace {

using nlohmann::json;

// one array of `per` values per pair from each pair's PairInfo (bool: stored as bytes)
template <typename T, typename F>
nb::ndarray<nb::numpy> per_pair(const pairs::PairBatch& b, std::initializer_list<size_t> shape, size_t per, F&& get) {
  using Stored = std::conditional_t<std::is_same_v<T, bool>, uint8_t, T>;
  std::vector<Stored> out(size_t(b.size) * per);
  for (int i = 0; i < b.size; ++i) get(b.info[size_t(i)], &out[size_t(i) * per]);
  return owned_array(std::move(out), shape, nb::dtype<T>());
}

// A batch as a dict of arrays (docs/python.md lists the keys)
nb::dict batch_dict(pairs::PairBatch b) {
  const size_t B = size_t(b.size), N = size_t(b.num_points);
  nb::dict d;
  d["start"] = owned_array(std::move(b.start), {B, 2, N, 3});
  d["goal"] = owned_array(std::move(b.goal), {B, 2, N, 3});
  d["valid"] = per_pair<bool>(b, {B, 2}, 2, [](const pairs::PairInfo& p, uint8_t* o) {
    o[0] = p.valid[0] != 0;
    o[1] = p.valid[1] != 0;
  });
  d["duplicated"] = per_pair<bool>(b, {B, 2}, 2, [](const pairs::PairInfo& p, uint8_t* o) {
    o[0] = p.duplicated[0] != 0;
    o[1] = p.duplicated[1] != 0;
  });
  d["episode"] = per_pair<int64_t>(b, {B}, 1, [](const pairs::PairInfo& p, int64_t* o) { *o = p.spec.episode; });
  d["start_frame"] = per_pair<int32_t>(b, {B}, 1, [](const pairs::PairInfo& p, int32_t* o) { *o = p.spec.start_frame; });
  d["goal_frame"] = per_pair<int32_t>(b, {B}, 1, [](const pairs::PairInfo& p, int32_t* o) { *o = p.spec.goal_frame; });
  d["reversed"] = per_pair<bool>(b, {B}, 1, [](const pairs::PairInfo& p, uint8_t* o) { *o = p.spec.reversed; });
  d["dataset"] = per_pair<int32_t>(b, {B}, 1, [](const pairs::PairInfo& p, int32_t* o) { *o = p.spec.dataset; });
  d["language_hash"] =
      per_pair<uint64_t>(b, {B}, 1, [](const pairs::PairInfo& p, uint64_t* o) { *o = p.language_hash; });
  const auto sim3s = [&](bool augmentation) {
    return per_pair<double>(b, {B, 2, 4, 4}, 32, [augmentation](const pairs::PairInfo& p, double* o) {
      for (int s = 0; s < 2; ++s) {
        const Eigen::Matrix4d m = (augmentation ? p.augmentation[s] : p.normalization[s]).matrix();
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) o[s * 16 + r * 4 + c] = m(r, c);
      }
    });
  };
  d["normalization"] = sim3s(false);
  d["augmentation"] = sim3s(true);
  if (b.image_size > 0) {
    const size_t S = size_t(b.image_size);
    d["image_valid"] = per_pair<bool>(b, {B}, 1, [](const pairs::PairInfo& p, uint8_t* o) { *o = p.image_valid != 0; });
    d["start_image"] = owned_array(std::move(b.start_image), {B, S, S, 3});
    d["goal_image"] = owned_array(std::move(b.goal_image), {B, S, S, 3});
  }
  return d;
}

struct Sampler {
  std::optional<pairs::PairSampler> s;
  train::TrainConfig config;

  nb::dict batch(int64_t first, int count) const {
    if (first < 0 || count < 1)
      throw StatusError(invalid_argument(fmt::format("batch of {} pairs from pair {}: needs first >= 0, count >= 1",
                                                     count, first)));
    pairs::PairBatch b;
    {
      nb::gil_scoped_release release;
      check(s->make_batch(first, count, &b));
    }
    return batch_dict(std::move(b));
  }
};

// The C++ prefetching loader: `threads` threads assemble batches first_batch,
// first_batch + stride, ... ahead of next(), which hands them out in order.
struct Loader {
  std::unique_ptr<pairs::PairLoader> loader;

  nb::dict next() {
    Result<pairs::PairBatch> r = internal_error("no batch");
    {
      nb::gil_scoped_release release;
      r = loader->next();
    }
    return batch_dict(value(std::move(r)));
  }
};

}  // namespace

void bind_pairs(nb::module_& m) {
  nb::class_<Sampler>(m, "PairSampler")
      .def(
          "__init__",
          [](Sampler* self, nb::handle dataset, const std::string& config_path, const std::string& config_json) {
            // a file: read as gala-train reads it (relative paths against its folder) with
            // the JSON as overrides; else the JSON is the whole configuration
            const json doc = json::parse(config_json);
            new (self) Sampler{};
            self->config = config_path.empty() ? value(train::config_from_json(doc, "<configuration>"))
                                               : value(train::load_config(config_path, doc));
            // None: the configuration's own data source (data.dataset or a data.datasets
            // mixture), opened as gala-train opens it
            const shard::Dataset* ds = dataset.is_none() ? nullptr : &dataset_of(dataset);
            nb::gil_scoped_release release;
            self->s = ds ? value(pairs::PairSampler::create(*ds, self->config.data.sampler))
                         : value(train::open_sampler(self->config.data));
          },
          nb::arg("dataset").none(), nb::arg("config_path"), nb::arg("config_json"))
      .def("batch", &Sampler::batch, nb::arg("first"), nb::arg("count"))
      .def_prop_ro("batch_size", [](const Sampler& s) { return s.config.train.batch_size; })
      .def_prop_ro("steps", [](const Sampler& s) { return s.config.train.steps; })
      .def_prop_ro("seed", [](const Sampler& s) { return s.config.seed; })
      .def_prop_ro("pairs_per_epoch", [](const Sampler& s) { return s.s->pairs_per_epoch(); })
      .def_prop_ro("num_candidates", [](const Sampler& s) { return s.s->num_candidates(); })
      .def_prop_ro("num_points", [](const Sampler& s) { return s.s->num_points(); })
      .def_prop_ro("image_size", [](const Sampler& s) { return s.s->image_size(); })
      .def_prop_ro("dataset_path", [](const Sampler& s) { return s.config.data.dataset; })
      // the mixture's entries as gala-train names them (path, weight, name); [] for one dataset
      .def_prop_ro("datasets",
                   [](const Sampler& s) {
                     nb::list out;
                     for (const train::DatasetEntry& e : s.config.data.datasets) {
                       nb::dict d;
                       d["path"] = e.path;
                       d["weight"] = e.weight;
                       d["name"] = e.name;
                       out.append(d);
                     }
                     return out;
                   })
      .def_prop_ro("options_json", [](const Sampler& s) { return pairs::options_to_json(s.s->options()).dump(); })
      .def("episode_id", [](const Sampler& s, int64_t i) {
        if (i < 0 || i >= s.s->num_episodes())
          throw StatusError(invalid_argument(fmt::format("episode ordinal {} out of range", i)));
        return s.s->episode_id(i);
      });

  nb::class_<Loader>(m, "PairLoader")
      .def(
          "__init__",
          [](Loader* self, const Sampler& s, int batch_size, int64_t first_batch, int64_t stride, int threads,
             int capacity) {
            if (batch_size < 1 || first_batch < 0 || stride < 1 || threads < 1 || capacity < 1)
              throw StatusError(invalid_argument(
                  fmt::format("loader needs batch_size, stride, threads, capacity >= 1 and first_batch >= 0 "
                              "(got {}, {}, {}, {}, {})",
                              batch_size, stride, threads, capacity, first_batch)));
            new (self) Loader{std::make_unique<pairs::PairLoader>(
                *s.s, pairs::LoaderOptions{.batch_size = batch_size,
                                           .first_batch = first_batch,
                                           .batch_stride = stride,
                                           .threads = threads,
                                           .capacity = capacity})};
          },
          nb::arg("sampler"), nb::arg("batch_size"), nb::arg("first_batch"), nb::arg("stride"), nb::arg("threads"),
          nb::arg("capacity"))
      .def("next", &Loader::next)
      .def_prop_ro("next_index", [](const Loader& l) { return l.loader->next_index(); })
      .def_prop_ro("wait_seconds", [](const Loader& l) { return l.loader->wait_seconds(); });

  m.def("read_pair_file", [](const std::string& path) {
    pairs::PairSet set = value(pairs::read_pair_file(path));
    nb::dict d = batch_dict(std::move(set.pairs));
    d["episode_ids"] = set.episode_ids;
    d["description_json"] = set.description.dump();
    return d;
  });

  m.def("read_latent_codes", [](const std::string& path) {
    pairs::LatentCodes c = value(pairs::read_latent_codes(path));
    nb::dict d;
    const size_t rows = c.codes_per_frame > 0 ? c.codes.size() / size_t(c.codes_per_frame) : 0;
    d["codes"] = owned_array(std::move(c.codes), {rows, size_t(c.codes_per_frame)});
    d["episode_row"] = owned_array(std::move(c.episode_row), {c.episode_ids.size()});
    d["episode_frames"] = c.episode_frames;
    d["episode_ids"] = c.episode_ids;
    d["codes_per_frame"] = c.codes_per_frame;
    d["codebook_size"] = c.codebook_size;
    d["horizon"] = c.horizon;
    d["description_json"] = c.description.dump();
    return d;
  });
  m.attr("NO_CODE") = pairs::kNoCode;
}

}  // namespace gala::py
