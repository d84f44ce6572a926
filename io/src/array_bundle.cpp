#include "array_bundle.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>

#include "calib/error.hpp"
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
  for (const auto& s : values) {
    Count(s.size());
    Put(s.data(), s.size(), at_);
    at_ += s.size();
  }
}

BundleReader::BundleReader(int fd, std::string name) : fd_(fd), name_(std::move(name)) {
  struct stat info {};
  if (fstat(fd, &info) != 0) throw Error(ErrorCode::kOther, name_ + ": cannot read the reader's result");
  const auto size = static_cast<std::uint64_t>(info.st_size);
  std::uint64_t at = 0;
  const auto count = [&] {
    std::uint64_t n = 0;
    if (size - at < sizeof n) throw Error(ErrorCode::kOther, name_ + ": the reader's result is truncated");
    PreadAll(fd_, &n, sizeof n, at, name_);
    at += sizeof n;
    return n;
  };
  const auto text = [&] {
    const std::uint64_t n = count();
    if (n > size - at) throw Error(ErrorCode::kOther, name_ + ": the reader's result is truncated");
    std::string s(n, '\0');
    PreadAll(fd_, s.data(), n, at, name_);
    at += n;
    return s;
  };
  while (at < size) {
    const std::string key = text();
    BundleRecord r;
    r.type = static_cast<BundleType>(count());
    r.rows = count();
    r.cols = count();
    if (r.type == BundleType::kStrings) {
      for (std::uint64_t i = 0; i < r.rows; ++i) r.strings.push_back(text());
    } else {
      const std::uint64_t element = ElementSize(r.type);
      if (element == 0 || (r.cols != 0 && r.rows > (size - at) / element / r.cols)) {
        throw Error(ErrorCode::kOther, name_ + ": the reader's result is malformed");
      }
      r.offset = at;
      at += r.rows * r.cols * element;
    }
    records_[key] = std::move(r);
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
  // where the kernel has them, and the pages populated in one call.
  AdviseHugePages(out, bytes);
  Populate(out, bytes);
  PreadAll(fd_, out, bytes, r.offset, name_);
}

}  // namespace calib::io::detail
