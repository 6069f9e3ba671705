// Progress line formatting and throttled printing.
#include "core/progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cmath>

namespace gala {

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  if (s < 60) return fmt::format("{:.1f} s", s);
  if (s < 3600) return fmt::format("{} min {:02} s", int(s / 60), int(s) % 60);
  return fmt::format("{} h {:02} min", int(s / 3600), (int(s) / 60) % 60);
}

Progress::Progress(std::string label, int64_t total, std::string unit, ProgressOptions options)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total), options_(options) {
  terminal_ = options_.force_terminal >= 0 ? options_.force_terminal == 1 : ::isatty(::fileno(options_.stream)) == 1;
  start_ = last_print_ = std::chrono::steady_clock::now();
}

Progress::~Progress() { finish(); }

std::string Progress::line() const {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const int64_t done = done_.load();
  const double rate = elapsed > 0 ? double(done) / elapsed : 0.0;
  std::string out = fmt::format("{}: {}", label_, done);
  if (total_ > 0)
    out += fmt::format("/{} {} ({:.1f}%)", total_, unit_, 100.0 * double(done) / double(total_));
  else
    out += " " + unit_;
  out += fmt::format(", {:.1f} {}/s", rate, unit_);
  if (total_ > 0 && done < total_ && rate > 0) out += ", eta " + format_duration(double(total_ - done) / rate);
  if (total_ > 0 && done >= total_) out += ", " + format_duration(elapsed);
  return out;
}

void Progress::add(int64_t n) {
  done_.fetch_add(n);
  if (options_.quiet) return;
  const auto now = std::chrono::steady_clock::now();
  const double interval = terminal_ ? options_.terminal_interval_s : options_.plain_interval_s;
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;
  if (std::chrono::duration<double>(now - last_print_).count() < interval) return;
  last_print_ = now;
  print(false);
}

void Progress::finish() {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (!options_.quiet) print(true);
}

void Progress::print(bool final) {
  const std::string text = line();
  if (terminal_) {
    std::fprintf(options_.stream, "\r\033[K%s%s", text.c_str(), final ? "\n" : "");
  } else {
    std::fprintf(options_.stream, "%s\n", text.c_str());
  }
  std::fflush(options_.stream);
}

}  // namespace gala
