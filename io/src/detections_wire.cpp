#include "detections_wire.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <memory>
#include <type_traits>
#include <vector>


#include "calib/error.hpp"
#include "joined_parallel_for.hpp"
#include "page_advice.hpp"

namespace calib::io::detail {
namespace {

constexpr std::uint64_t kPage = 4096;

std::uint64_t RoundUp(std::uint64_t v) { return (v + kPage - 1) / kPage * kPage; }

std::uint64_t SizeOf(WireType t) {
  switch (t) {
    case WireType::kU8: return 1;
    case WireType::kI32: return 4;
    case WireType::kI64: return 8;
    case WireType::kF32: return 4;
    case WireType::kF64: return 8;
  }
  return 0;
}

// One column's copy from the memory file into its array: `count` values of
// `type` at `offset`, to `out` (elements of out_size bytes; a float32 column
// read into doubles is widened).
struct ColumnCopy {
  char* out = nullptr;
  std::uint64_t out_size = 0;
  WireType type = WireType::kF64;
  std::uint64_t count = 0;
  std::uint64_t offset = 0;
};

class WireReader {
 public:
  WireReader(int fd, const std::string& name) : fd_(fd), name_(name) {
    struct stat info {};
    if (fstat(fd, &info) != 0) Fail();
    size_ = static_cast<std::uint64_t>(info.st_size);
  }

  std::uint64_t Count() {
    std::uint64_t n = 0;
    Raw(&n, sizeof n, at_);
    at_ += sizeof n;
    return n;
  }
  std::string Text() {
    const std::uint64_t n = Count();
    if (n > size_ - at_) Fail();
    std::string s(n, '\0');
    Raw(s.data(), n, at_);
    at_ += n;
    return s;
  }

  // Plans the values of a column record whose header was read: `count`
  // elements of `type`, converted to Out. Checks that they lie in the file
  // and that the conversion is one the wire allows; CopyAll copies them.
  template <typename Out>
  void Column(WireType type, std::uint64_t count, Out* out) {
    const std::uint64_t element = SizeOf(type);
    if (element == 0) Fail();
    const std::uint64_t begin = RoundUp(at_);
    if (begin > size_ || count > (size_ - begin) / element) Fail();
    if (type != Native<Out>()) {
      // float32 to double is exact: the same values libhdf5's conversion gave.
      if (!std::is_same_v<Out, double> || type != WireType::kF32) Fail();
    }
    AdviseHugePages(out, count * sizeof(Out));
    copies_.push_back({reinterpret_cast<char*>(out), sizeof(Out), type, count, begin});
    at_ = begin + count * element;
  }

  // Copies every planned column, in blocks of 1 MiB of the arrays spread
  // over the threads: the first touch of fresh pages, not the copy, is most
  // of a read's time, and on two cores it takes half as long. Each block
  // frees its pages of the memory file once copied, so that the memory file
  // shrinks as the arrays grow. The values do not depend on the split.
  void CopyAll() const {
    constexpr std::uint64_t kBlockBytes = 1 << 20;
    struct Block {
      const ColumnCopy* copy;
      std::uint64_t first, count;
    };
    std::vector<Block> blocks;
    for (const ColumnCopy& c : copies_) {
      const std::uint64_t per_block = std::max<std::uint64_t>(1, kBlockBytes / c.out_size);
      for (std::uint64_t first = 0; first < c.count; first += per_block)
        blocks.push_back({&c, first, std::min(per_block, c.count - first)});
    }
    JoinedParallelFor(blocks.size(), [&](std::size_t b) {
      const Block& block = blocks[b];
      const ColumnCopy& c = *block.copy;
      char* out = c.out + block.first * c.out_size;
      Populate(out, block.count * c.out_size);
      const std::uint64_t element = SizeOf(c.type);
      const std::uint64_t offset = c.offset + block.first * element;
      if (element == c.out_size) {
        Raw(out, block.count * element, offset);
      } else {
        // Widened through a small buffer that stays in the cache: its 16
        // pages come back from the heap block after block, where a fresh
        // buffer of the block's size faulted in 128 each time (10-15 us a
        // page on the development VM).
        constexpr std::uint64_t kStage = 16384;
        std::unique_ptr<float[]> stage(new float[kStage]);
        auto* wide = reinterpret_cast<double*>(out);
        for (std::uint64_t done = 0; done < block.count; done += kStage) {
          const std::uint64_t n = std::min(kStage, block.count - done);
          Raw(stage.get(), n * element, offset + done * element);
          for (std::uint64_t i = 0; i < n; ++i) wide[done + i] = static_cast<double>(stage[i]);
        }
      }
      // Whole pages only; a failure only costs memory, never the answer.
      const std::uint64_t from = RoundUp(offset);
      const std::uint64_t to = (offset + block.count * element) / kPage * kPage;
      if (to > from) {
        fallocate(fd_, FALLOC_FL_PUNCH_HOLE | FALLOC_FL_KEEP_SIZE, static_cast<off_t>(from),
                  static_cast<off_t>(to - from));
      }
    });
  }

  void End() const {
    if (at_ != size_) Fail();
  }

  [[noreturn]] void Fail() const {
    throw Error(ErrorCode::kOther, name_ + ": the guarded reader handed back a truncated result");
  }

 private:
  template <typename T>
  static constexpr WireType Native() {
    if constexpr (std::is_same_v<T, std::uint8_t>) return WireType::kU8;
    else if constexpr (std::is_same_v<T, int>) return WireType::kI32;
    else if constexpr (std::is_same_v<T, std::int64_t>) return WireType::kI64;
    else if constexpr (std::is_same_v<T, float>) return WireType::kF32;
    else return WireType::kF64;
  }

  void Raw(void* p, std::uint64_t n, std::uint64_t offset) const {
    if (offset > size_ || n > size_ - offset) Fail();
    auto* dst = static_cast<char*>(p);
    while (n > 0) {
      const ssize_t got = pread(fd_, dst, n, static_cast<off_t>(offset));
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) Fail();
      dst += got;
      offset += static_cast<std::uint64_t>(got);
      n -= static_cast<std::uint64_t>(got);
    }
  }

  int fd_;
  const std::string& name_;
  std::uint64_t size_ = 0;
  std::uint64_t at_ = 0;
  std::vector<ColumnCopy> copies_;
};

}  // namespace

void WireWriter::Put(const void* data, size_t size, std::uint64_t offset) {
  const auto* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = pwrite(fd_, p, size, static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      throw Error(ErrorCode::kOther, std::string("cannot hand the result back (") +
                                         std::strerror(n < 0 ? errno : ENOSPC) + ")");
    }
    p += n;
    offset += static_cast<std::uint64_t>(n);
    size -= static_cast<size_t>(n);
  }
}

void WireWriter::Count(std::uint64_t n) {
  Put(&n, sizeof n, at_);
  at_ += sizeof n;
}

void WireWriter::Text(const std::string& s) {
  Count(s.size());
  Put(s.data(), s.size(), at_);
  at_ += s.size();
}

void WireWriter::Attributes(const Detections& d) {
  Count(d.class_names.size());
  for (const auto& c : d.class_names) Text(c);
  Text(d.split);
  Text(d.corruption);
  Count(d.severity ? 1 : 0);
  Count(static_cast<std::uint64_t>(d.severity.value_or(0)));
}

void WireWriter::BeginColumn(WireColumn column, WireType type, std::uint64_t rows,
                             std::uint64_t cols) {
  Count(static_cast<std::uint64_t>(column));
  Count(static_cast<std::uint64_t>(type));
  Count(rows * cols);
  element_ = SizeOf(type);
  column_at_ = RoundUp(at_);
  at_ = column_at_ + rows * cols * element_;
  // Sizes the file now: a column nobody fills (no rows) still reads back.
  if (ftruncate(fd_, static_cast<off_t>(at_)) != 0) {
    throw Error(ErrorCode::kOther, std::string("cannot hand the result back (") +
                                       std::strerror(errno) + ")");
  }
}

void WireWriter::Values(std::uint64_t first, const void* data, std::uint64_t count) {
  Put(data, count * element_, column_at_ + first * element_);
}

void WireWriter::End() {
  Count(static_cast<std::uint64_t>(WireColumn::kEnd));
}

Detections ReadWire(const std::vector<int>& fds, const std::string& name, bool float32_boxes) {
  if (fds.empty()) throw Error(ErrorCode::kOther, name + ": no result to read");
  std::vector<WireReader> readers;
  readers.reserve(fds.size());
  for (int fd : fds) readers.emplace_back(fd, name);
  Detections d;
  std::vector<bool> seen(static_cast<size_t>(WireColumn::kEnd), false);
  for (size_t part = 0; part < readers.size(); ++part) {
    WireReader& r = readers[part];
    // Every part carries the attributes; the first part's are kept, and the
    // others must say the same.
    std::vector<std::string> class_names;
    const std::uint64_t classes = r.Count();
    for (std::uint64_t c = 0; c < classes; ++c) class_names.push_back(r.Text());
    std::string split = r.Text();
    std::string corruption = r.Text();
    const bool has_severity = r.Count() != 0;
    const auto severity = static_cast<std::int64_t>(r.Count());
    if (part == 0) {
      d.class_names = std::move(class_names);
      d.split = std::move(split);
      d.corruption = std::move(corruption);
      if (has_severity) d.severity = severity;
    } else if (class_names != d.class_names || split != d.split || corruption != d.corruption ||
               has_severity != d.severity.has_value() || (has_severity && severity != *d.severity)) {
      r.Fail();
    }

    auto floats = [&](std::optional<Eigen::ArrayXd>& a, WireType type, std::uint64_t count) {
      a.emplace(static_cast<Eigen::Index>(count));
      r.Column(type, count, a->data());
    };
    auto boxes = [&](std::optional<BoxArray>& a, std::optional<BoxArrayF>& single, WireType type,
                     std::uint64_t count) {
      if (count % kBoxDims != 0) r.Fail();
      const auto rows = static_cast<Eigen::Index>(count / kBoxDims);
      if (float32_boxes && type == WireType::kF32) {
        single.emplace(rows, kBoxDims);
        r.Column(type, count, single->data());
      } else {
        a.emplace(rows, kBoxDims);
        r.Column(type, count, a->data());
      }
    };
    std::optional<BoxArrayF> never;  // var_calibrated is always widened
    while (true) {
      const std::uint64_t column = r.Count();
      if (column == static_cast<std::uint64_t>(WireColumn::kEnd)) break;
      if (column > static_cast<std::uint64_t>(WireColumn::kEnd) || seen[column]) r.Fail();
      seen[column] = true;
      const auto type = static_cast<WireType>(r.Count());
      const std::uint64_t count = r.Count();
      const auto n = static_cast<Eigen::Index>(count);
      switch (static_cast<WireColumn>(column)) {
        case WireColumn::kSample: d.sample.resize(n); r.Column(type, count, d.sample.data()); break;
        case WireColumn::kLabel: d.label.resize(n); r.Column(type, count, d.label.data()); break;
        case WireColumn::kLogit: d.logit.resize(n); r.Column(type, count, d.logit.data()); break;
        case WireColumn::kMatched: d.matched.resize(n); r.Column(type, count, d.matched.data()); break;
        case WireColumn::kCenterDist:
          d.center_dist.resize(n);
          r.Column(type, count, d.center_dist.data());
          break;
        case WireColumn::kEgoDist: floats(d.ego_dist, type, count); break;
        case WireColumn::kDensity: floats(d.density, type, count); break;
        case WireColumn::kZDens: floats(d.z_dens, type, count); break;
        case WireColumn::kScoreCalibrated: floats(d.score_calibrated, type, count); break;
        case WireColumn::kMean: boxes(d.mean, d.f32.mean, type, count); break;
        case WireColumn::kVar: boxes(d.var, d.f32.var, type, count); break;
        case WireColumn::kGt: boxes(d.gt, d.f32.gt, type, count); break;
        case WireColumn::kVarCalibrated: boxes(d.var_calibrated, never, type, count); break;
        case WireColumn::kEnd: break;
      }
    }
    r.End();
  }
  for (auto required : {WireColumn::kSample, WireColumn::kLabel, WireColumn::kLogit,
                        WireColumn::kMatched}) {
    if (!seen[static_cast<size_t>(required)]) readers.front().Fail();
  }
  if (!seen[static_cast<size_t>(WireColumn::kCenterDist)]) readers.front().Fail();
  for (const WireReader& r : readers) r.CopyAll();
  return d;
}

}  // namespace calib::io::detail
