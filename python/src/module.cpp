// gala._gala: the extension module behind the `gala` Python package (python/gala/).
#include "common.h"

#include "core/log.h"

NB_MODULE(_gala, m) {
  gala::log::set_program("gala");
  m.doc() = "gala's C++ library: datasets, pair sampling, embodiments and MANO (use the `gala` package)";
  m.attr("__version__") = GALA_VERSION;
  gala::py::bind_errors(m);
  gala::py::bind_dataset(m);
  gala::py::bind_pairs(m);
  gala::py::bind_embodiment(m);
  gala::py::bind_mano(m);
}
