#include "calib/io/sha256.hpp"

#include <fcntl.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <memory>
#include <vector>

#include "calib/error.hpp"

namespace calib::io {
namespace {

// OpenSSL's libcrypto picks its SHA-256 code at run time (SHA-NI, AVX2,
// SSSE3 or scalar): about 2 GB/s with SHA-NI, against 0.2 GB/s for the
// portable C++ this replaced, which was a third of the fixed cost of a fit.
class Sha256 {
 public:
  Sha256() : ctx_(EVP_MD_CTX_new(), EVP_MD_CTX_free) {
    if (!ctx_ || EVP_DigestInit_ex(ctx_.get(), EVP_sha256(), nullptr) != 1) Fail();
  }
  void Update(const void* data, size_t size) {
    if (size > 0 && EVP_DigestUpdate(ctx_.get(), data, size) != 1) Fail();
  }
  std::string HexDigest() {
    unsigned char digest[EVP_MAX_MD_SIZE];
    unsigned int length = 0;
    if (EVP_DigestFinal_ex(ctx_.get(), digest, &length) != 1) Fail();
    static const char* hex = "0123456789abcdef";
    std::string out;
    out.reserve(2 * length);
    for (unsigned int i = 0; i < length; ++i) {
      out += hex[digest[i] >> 4];
      out += hex[digest[i] & 0xf];
    }
    return out;
  }

 private:
  [[noreturn]] static void Fail() {
    throw Error(ErrorCode::kOther, "SHA-256: libcrypto failed (out of memory?)");
  }
  std::unique_ptr<EVP_MD_CTX, void (*)(EVP_MD_CTX*)> ctx_;
};

}  // namespace

std::string Sha256Hex(std::string_view bytes) {
  Sha256 h;
  h.Update(bytes.data(), bytes.size());
  return h.HexDigest();
}

std::string Sha256OfFile(const std::filesystem::path& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    throw Error(ErrorCode::kOther, path.string() + ": cannot open to hash it (" +
                                       std::strerror(errno) + ")");
  }
  const std::unique_ptr<int, void (*)(int*)> closer(new int(fd), [](int* f) {
    close(*f);
    delete f;
  });
  // Sequential read-ahead; blocks of 1 MiB stay in the cache between the
  // read and the hash.
  posix_fadvise(fd, 0, 0, POSIX_FADV_SEQUENTIAL);
  Sha256 h;
  std::vector<char> buffer(1 << 20);
  while (true) {
    const ssize_t n = read(fd, buffer.data(), buffer.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      throw Error(ErrorCode::kOther, path.string() + ": cannot read to hash it (" +
                                         std::strerror(errno) + ")");
    }
    if (n == 0) break;
    h.Update(buffer.data(), static_cast<size_t>(n));
  }
  return h.HexDigest();
}

}  // namespace calib::io
