#include "detections_wire.hpp"

#include <sys/uio.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <deque>
#include <vector>

#include "calib/error.hpp"

namespace calib::io::detail {
namespace {

// Collects the pieces (small headers and whole arrays) and writes them
// with writev, so that the arrays are never copied in user space.
class Writer {
 public:
  void Count(std::uint64_t n) {
    headers_.push_back(n);
    Piece(&headers_.back(), sizeof n);
  }
  void Text(const std::string& s) {
    Count(s.size());
    Piece(s.data(), s.size());
  }
  template <typename Array>
  void Values(const Array& a) {
    Count(static_cast<std::uint64_t>(a.size()));
    Piece(a.data(), static_cast<size_t>(a.size()) * sizeof(typename Array::Scalar));
  }
  template <typename Array>
  void Optional(const std::optional<Array>& a) {
    Count(a ? 1 : 0);
    if (a) Values(*a);
  }
  void Flush(int fd) {
    size_t next = 0;
    while (next < pieces_.size()) {
      const int batch = static_cast<int>(std::min<size_t>(pieces_.size() - next, 512));
      const ssize_t n = writev(fd, pieces_.data() + next, batch);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) throw Error(ErrorCode::kOther, std::string("cannot hand the result back (") +
                                                   std::strerror(errno) + ")");
      // Skip what was written; a partial piece stays, shortened.
      auto left = static_cast<size_t>(n);
      while (left > 0 && left >= pieces_[next].iov_len) left -= pieces_[next++].iov_len;
      if (left > 0) {
        pieces_[next].iov_base = static_cast<char*>(pieces_[next].iov_base) + left;
        pieces_[next].iov_len -= left;
      }
      while (next < pieces_.size() && pieces_[next].iov_len == 0) ++next;
    }
  }

 private:
  void Piece(const void* p, size_t n) {
    if (n > 0) pieces_.push_back(iovec{const_cast<void*>(p), n});
  }
  std::deque<std::uint64_t> headers_;  // stable addresses for the pieces
  std::vector<iovec> pieces_;
};

class Reader {
 public:
  Reader(std::string_view in, const std::string& name) : in_(in), name_(name) {}
  std::uint64_t Count() {
    std::uint64_t n = 0;
    Raw(&n, sizeof n);
    return n;
  }
  std::string Text() {
    const std::uint64_t n = Count();
    Need(n);
    std::string s(in_.substr(at_, n));
    at_ += n;
    return s;
  }
  template <typename Array>
  void Values(Array& a) {
    constexpr std::uint64_t cols = Array::ColsAtCompileTime;
    static_assert(cols > 0, "arrays with a fixed number of columns only");
    const std::uint64_t n = Count();
    if (n % cols != 0) Fail();
    Need(n, sizeof(typename Array::Scalar));
    a.resize(static_cast<Eigen::Index>(n / cols), Eigen::NoChange);
    Raw(a.data(), n * sizeof(typename Array::Scalar));
  }
  template <typename Array>
  void Optional(std::optional<Array>& a) {
    if (Count() == 0) return;
    a.emplace();
    Values(*a);
  }
  void End() const {
    if (at_ != in_.size()) Fail();
  }
  // Fails unless `count` items of `each` bytes remain.
  void Need(std::uint64_t count, std::uint64_t each = 1) const {
    if (count > (in_.size() - at_) / each) Fail();
  }

 private:
  void Raw(void* p, size_t n) {
    Need(n);
    if (n > 0) std::memcpy(p, in_.data() + at_, n);
    at_ += n;
  }
  [[noreturn]] void Fail() const {
    throw Error(ErrorCode::kOther, name_ + ": the guarded reader handed back a truncated result");
  }
  std::string_view in_;
  const std::string& name_;
  size_t at_ = 0;
};

}  // namespace

void WriteEncodedDetections(const Detections& d, int fd) {
  Writer w;
  w.Count(d.class_names.size());
  for (const auto& c : d.class_names) w.Text(c);
  w.Text(d.split);
  w.Text(d.corruption);
  w.Count(d.severity ? 1 : 0);
  w.Count(static_cast<std::uint64_t>(d.severity.value_or(0)));
  w.Values(d.sample);
  w.Values(d.label);
  w.Values(d.logit);
  w.Values(d.matched);
  w.Values(d.center_dist);
  w.Optional(d.ego_dist);
  w.Optional(d.density);
  w.Optional(d.z_dens);
  w.Optional(d.mean);
  w.Optional(d.var);
  w.Optional(d.gt);
  w.Optional(d.score_calibrated);
  w.Optional(d.var_calibrated);
  w.Flush(fd);
}

Detections DecodeDetections(std::string_view bytes, const std::string& name) {
  Reader r(bytes, name);
  Detections d;
  const std::uint64_t classes = r.Count();
  r.Need(classes, sizeof(std::uint64_t));  // each name starts with its length
  for (std::uint64_t c = 0; c < classes; ++c) d.class_names.push_back(r.Text());
  d.split = r.Text();
  d.corruption = r.Text();
  const bool has_severity = r.Count() != 0;
  const auto severity = static_cast<std::int64_t>(r.Count());
  if (has_severity) d.severity = severity;
  r.Values(d.sample);
  r.Values(d.label);
  r.Values(d.logit);
  r.Values(d.matched);
  r.Values(d.center_dist);
  r.Optional(d.ego_dist);
  r.Optional(d.density);
  r.Optional(d.z_dens);
  r.Optional(d.mean);
  r.Optional(d.var);
  r.Optional(d.gt);
  r.Optional(d.score_calibrated);
  r.Optional(d.var_calibrated);
  r.End();
  return d;
}

}  // namespace calib::io::detail
