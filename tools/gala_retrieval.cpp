// gala-retrieval: cross-embodiment retrieval metrics (R@1, P@k, mAP) over annotated
// transitions given as JSON Lines of {embodiment, label, feature}.
#include <iostream>

#include "eval/retrieval.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{"Cross-embodiment latent-action retrieval: R@1, P@k and mAP, macro-averaged", "gala-retrieval"};
  std::string input;
  bool json = false;
  gala::eval::RetrievalOptions o;
  app.add_option("items", input, "JSON Lines file: one {embodiment, label, feature} per line")->required();
  app.add_option("-k", o.precision_k, "k of P@k")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_flag("--json", json, "print the report as JSON");
  return gala::tools::run_tool(app, argc, argv, [&] {
    const auto items = gala::value_or_throw(gala::eval::load_retrieval_items(input));
    const auto report = gala::value_or_throw(gala::eval::cross_embodiment_retrieval(items, o));
    std::cout << (json ? report.to_json().dump(1) + "\n" : report.to_text());
    return 0;
  });
}
