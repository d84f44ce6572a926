#include "array_bundle.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "calib/error.hpp"
#include "joined_parallel_for.hpp"
#include "page_advice.hpp"

namespace calib::io::detail {
namespace {

void PreadAll(int fd, void* out, std::uint64_t size, std::uint64_t offset, const std::string& name) {
  auto* p = static_cast<char*>(out);
  while (size > 0) {
    const ssize_t n = pread(fd, p, size, static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw Error(ErrorCode::kOther, name + ": the reader's result is truncated");
    p += n;
    size -= static_cast<std::uint64_t>(n);
    offset += static_cast<std::uint64_t>(n);
  }
}

}  // namespace

std::uint64_t ElementSize(BundleType type) {
  switch (type) {
    case BundleType::kI64: case BundleType::kF64: case BundleType::kF64Columns: return 8;
    case BundleType::kI32: case BundleType::kF32: return 4;
    case BundleType::kStrings: return 0;
  }
  return 0;
}

void BundleWriter::Put(const void* data, std::uint64_t size, std::uint64_t offset) {
  const auto* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = pwrite(fd_, p, size, static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw Error(ErrorCode::kOther, "cannot write the reader's result (memory file)");
    p += n;
    size -= static_cast<std::uint64_t>(n);
    offset += static_cast<std::uint64_t>(n);
  }
}

void BundleWriter::Count(std::uint64_t n) {
  Put(&n, sizeof n, at_);
  at_ += sizeof n;
}

void BundleWriter::Begin(const std::string& name, BundleType type, std::uint64_t rows, std::uint64_t cols) {
  Count(name.size());
  Put(name.data(), name.size(), at_);
  at_ += name.size();
  Count(static_cast<std::uint64_t>(type));
  Count(rows);
  Count(cols);
  element_ = ElementSize(type);
  values_at_ = at_;
  at_ += rows * cols * element_;
}

void BundleWriter::Values(std::uint64_t first, const void* data, std::uint64_t count) {
  Put(data, count * element_, values_at_ + first * element_);
}

void BundleWriter::Strings(const std::string& name, const std::vector<std::string>& values) {
  Begin(name, BundleType::kStrings, values.size(), 1);
  // One write for the whole list (a write a string was 80,000 system calls
  // for 40,000 sample tokens).
  std::string bytes;
  for (const auto& s : values) {
    const std::uint64_t n = s.size();
    bytes.append(reinterpret_cast<const char*>(&n), sizeof n);
    bytes += s;
  }
  Put(bytes.data(), bytes.size(), at_);
  at_ += bytes.size();
}

BundleReader::BundleReader(int fd, std::string name) : name_(std::move(name)) { Index(fd); }

BundleReader::BundleReader(const std::vector<int>& fds, std::string name) : name_(std::move(name)) {
  for (int fd : fds) Index(fd);
}

namespace {

// Reads the index of a bundle through a buffer: a bundle's strings (40,000
// sample tokens) were two preads each.
class BufferedCursor {
 public:
  BufferedCursor(int fd, std::uint64_t size, const std::string& name) : fd_(fd), size_(size), name_(name) {}
  std::uint64_t at() const { return at_; }
  std::uint64_t left() const { return size_ - at_; }
  void Skip(std::uint64_t n) { at_ += n; }
  void Read(void* out, std::uint64_t n) {
    if (n > left()) throw Error(ErrorCode::kOther, name_ + ": the reader's result is truncated");
    auto* o = static_cast<char*>(out);
    while (n > 0) {
      if (at_ < begin_ || at_ >= begin_ + buffer_.size()) Fill();
      const std::uint64_t take = std::min<std::uint64_t>(n, begin_ + buffer_.size() - at_);
      std::memcpy(o, buffer_.data() + (at_ - begin_), take);
      o += take;
      at_ += take;
      n -= take;
    }
  }

 private:
  void Fill() {
    begin_ = at_;
    buffer_.resize(static_cast<size_t>(std::min<std::uint64_t>(kBuffer, size_ - at_)));
    PreadAll(fd_, buffer_.data(), buffer_.size(), begin_, name_);
  }
  static constexpr std::uint64_t kBuffer = 64 << 10;
  int fd_;
  std::uint64_t size_;
  const std::string& name_;
  std::uint64_t at_ = 0, begin_ = 0;
  std::vector<char> buffer_;
};

}  // namespace

void BundleReader::Index(int fd) {
  struct stat info {};
  if (fstat(fd, &info) != 0) throw Error(ErrorCode::kOther, name_ + ": cannot read the reader's result");
  BufferedCursor in(fd, static_cast<std::uint64_t>(info.st_size), name_);
  const auto count = [&] {
    std::uint64_t n = 0;
    in.Read(&n, sizeof n);
    return n;
  };
  const auto text = [&] {
    const std::uint64_t n = count();
    if (n > in.left()) throw Error(ErrorCode::kOther, name_ + ": the reader's result is truncated");
    std::string s(n, '\0');
    in.Read(s.data(), n);
    return s;
  };
  while (in.left() > 0) {
    const std::string key = text();
    BundleRecord r;
    r.fd = fd;
    r.type = static_cast<BundleType>(count());
    r.rows = count();
    r.cols = count();
    if (r.type == BundleType::kStrings) {
      for (std::uint64_t i = 0; i < r.rows; ++i) r.strings.push_back(text());
    } else {
      const std::uint64_t element = ElementSize(r.type);
      if (element == 0 || (r.cols != 0 && r.rows > in.left() / element / r.cols)) {
        throw Error(ErrorCode::kOther, name_ + ": the reader's result is malformed");
      }
      r.offset = in.at();
      in.Skip(r.rows * r.cols * element);
    }
    if (!records_.emplace(key, std::move(r)).second) {
      throw Error(ErrorCode::kOther, name_ + ": the reader's result is malformed (" + key + " twice)");
    }
  }
}

const BundleRecord& BundleReader::At(const std::string& key) const {
  const auto it = records_.find(key);
  if (it == records_.end()) throw Error(ErrorCode::kOther, name_ + ": the reader's result lacks " + key);
  return it->second;
}

void BundleReader::Copy(const std::string& key, void* out) const {
  const BundleRecord& r = At(key);
  const std::uint64_t bytes = r.rows * r.cols * ElementSize(r.type);
  // Faulting fresh pages one by one was most of a read's time: huge pages
  // where the kernel has them, and the pages populated in one call. The
  // copy of a large record (the kernel's page zeroing and copying, 0.4 s
  // of the main thread for 1.1 M predictions) runs in blocks on every core.
  AdviseHugePages(out, bytes);
  constexpr std::uint64_t kBlock = 4 << 20;
  auto* bytes_out = static_cast<char*>(out);
  // Threads joined before it returns: a guarded read may fork next.
  JoinedParallelFor(static_cast<size_t>((bytes + kBlock - 1) / kBlock), [&](size_t b) {
    const std::uint64_t from = b * kBlock, size = std::min(kBlock, bytes - from);
    Populate(bytes_out + from, size);
    PreadAll(r.fd, bytes_out + from, size, r.offset + from, name_);
  });
}

}  // namespace calib::io::detail
