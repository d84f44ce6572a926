#include "calib/io/sha256.hpp"

#include <dlfcn.h>
#include <fcntl.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "calib/error.hpp"

namespace calib::io {
namespace {

// OpenSSL's libcrypto picks its SHA-256 code at run time (SHA-NI, AVX2,
// SSSE3 or scalar): about 2 GB/s with SHA-NI, against 0.2 GB/s for the
// portable C++ this replaced, which was a third of the fixed cost of a fit.
// It is loaded at the first hash rather than linked: loading it took 4 ms of
// every calib process's start, and the first hash runs in a thread beside
// the guarded reader (ReadAndHashDetections), off the critical path.
struct Crypto {
  EVP_MD_CTX* (*ctx_new)();
  void (*ctx_free)(EVP_MD_CTX*);
  const EVP_MD* (*sha256)();
  int (*init)(EVP_MD_CTX*, const EVP_MD*, ENGINE*);
  int (*update)(EVP_MD_CTX*, const void*, size_t);
  int (*final)(EVP_MD_CTX*, unsigned char*, unsigned int*);
};

template <typename F>
void Resolve(void* handle, const char* name, F* out, std::string* missing) {
  *out = reinterpret_cast<F>(dlsym(handle, name));
  if (!*out) *missing += std::string(missing->empty() ? "" : ", ") + name;
}

const Crypto& LoadCrypto() {
  static std::once_flag once;
  static Crypto crypto{};
  static std::string failure;
  std::call_once(once, [] {
    // Never closed: libcrypto lives as long as the process.
    void* handle = dlopen(CALIB_LIBCRYPTO_SONAME, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* why = dlerror();
      failure = std::string("SHA-256 needs OpenSSL's ") + CALIB_LIBCRYPTO_SONAME +
                ", which could not be loaded (" + (why ? why : "unknown reason") +
                "); install OpenSSL 3's libcrypto (Debian: libssl3)";
      return;
    }
    std::string missing;
    Resolve(handle, "EVP_MD_CTX_new", &crypto.ctx_new, &missing);
    Resolve(handle, "EVP_MD_CTX_free", &crypto.ctx_free, &missing);
    Resolve(handle, "EVP_sha256", &crypto.sha256, &missing);
    Resolve(handle, "EVP_DigestInit_ex", &crypto.init, &missing);
    Resolve(handle, "EVP_DigestUpdate", &crypto.update, &missing);
    Resolve(handle, "EVP_DigestFinal_ex", &crypto.final, &missing);
    if (!missing.empty()) {
      failure = std::string("SHA-256: ") + CALIB_LIBCRYPTO_SONAME + " lacks " + missing +
                "; install OpenSSL 3's libcrypto (Debian: libssl3)";
    }
  });
  if (!failure.empty()) throw Error(ErrorCode::kOther, failure);
  return crypto;
}

class Sha256 {
 public:
  Sha256() : crypto_(LoadCrypto()), ctx_(crypto_.ctx_new(), crypto_.ctx_free) {
    if (!ctx_ || crypto_.init(ctx_.get(), crypto_.sha256(), nullptr) != 1) Fail();
  }
  void Update(const void* data, size_t size) {
    if (size > 0 && crypto_.update(ctx_.get(), data, size) != 1) Fail();
  }
  std::string HexDigest() {
    unsigned char digest[EVP_MAX_MD_SIZE];
    unsigned int length = 0;
    if (crypto_.final(ctx_.get(), digest, &length) != 1) Fail();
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
  const Crypto& crypto_;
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
