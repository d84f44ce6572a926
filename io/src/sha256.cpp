#include "calib/io/sha256.hpp"

#include <dlfcn.h>
#include <fcntl.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>

#include "calib/error.hpp"
#include "sha256_engine.hpp"
#include "sha256_ni.hpp"

namespace calib::io {
namespace {

// Where the CPU has the SHA extensions, calib's own compression runs on them
// (sha256_ni.cpp, about 2 GB/s). Elsewhere OpenSSL's libcrypto picks its
// code at run time (AVX2, SSSE3 or scalar), against 0.2 GB/s for the
// portable C++ it replaced. It is loaded at the first hash that needs it
// rather than linked: loading it took 4 ms of every calib process's start
// (and 4-5 ms of the hash beside the guarded reader, which the SHA
// extensions now save).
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

// One hash in progress, on the SHA extensions where the CPU has them and on
// libcrypto otherwise.
class Sha256 {
 public:
  explicit Sha256(detail::Sha256Engine engine) {
    using detail::Sha256Engine;
    sha_ni_ = engine == Sha256Engine::kShaNi ||
              (engine == Sha256Engine::kAuto && detail::CpuHasShaNi());
    if (sha_ni_) return;
    crypto_ = &LoadCrypto();
    ctx_ = {crypto_->ctx_new(), crypto_->ctx_free};
    if (!ctx_ || crypto_->init(ctx_.get(), crypto_->sha256(), nullptr) != 1) Fail();
  }

  void Update(const void* data, size_t size) {
    if (size == 0) return;
    if (!sha_ni_) {
      if (crypto_->update(ctx_.get(), data, size) != 1) Fail();
      return;
    }
    auto bytes = static_cast<const unsigned char*>(data);
    length_ += size;
    if (pending_ > 0) {
      const size_t take = std::min(size, sizeof block_ - pending_);
      std::memcpy(block_ + pending_, bytes, take);
      pending_ += take;
      bytes += take;
      size -= take;
      if (pending_ < sizeof block_) return;
      detail::ShaNiCompress(state_, block_, 1);
      pending_ = 0;
    }
    const size_t whole = size / 64;
    if (whole > 0) detail::ShaNiCompress(state_, bytes, whole);
    std::memcpy(block_, bytes + 64 * whole, size - 64 * whole);
    pending_ = size - 64 * whole;
  }

  std::string HexDigest() {
    unsigned char digest[EVP_MAX_MD_SIZE];
    unsigned int length = 0;
    if (sha_ni_) {
      // FIPS 180-4, 5.1.1: a one bit, zeros to 56 bytes modulo 64, and the
      // message length in bits, big-endian.
      const std::uint64_t bits = static_cast<std::uint64_t>(length_) * 8;
      unsigned char tail[128] = {0x80};
      const size_t pad = (pending_ < 56 ? 56 : 120) - pending_;
      for (int i = 0; i < 8; ++i) tail[pad + i] = static_cast<unsigned char>(bits >> (56 - 8 * i));
      Update(tail, pad + 8);
      for (int i = 0; i < 8; ++i) {
        for (int j = 0; j < 4; ++j)
          digest[4 * i + j] = static_cast<unsigned char>(state_[i] >> (24 - 8 * j));
      }
      length = 32;
    } else if (crypto_->final(ctx_.get(), digest, &length) != 1) {
      Fail();
    }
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

  bool sha_ni_ = false;
  // FIPS 180-4, 5.3.3: the initial hash value.
  std::uint32_t state_[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                             0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  unsigned char block_[64] = {};
  size_t pending_ = 0;
  size_t length_ = 0;
  const Crypto* crypto_ = nullptr;
  std::unique_ptr<EVP_MD_CTX, void (*)(EVP_MD_CTX*)> ctx_{nullptr, nullptr};
};

}  // namespace

std::string detail::Sha256HexWith(Sha256Engine engine, std::string_view bytes) {
  Sha256 h(engine);
  h.Update(bytes.data(), bytes.size());
  return h.HexDigest();
}

std::string Sha256Hex(std::string_view bytes) {
  return detail::Sha256HexWith(detail::Sha256Engine::kAuto, bytes);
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
  const auto unreadable = [&path] {
    return Error(ErrorCode::kOther, path.string() + ": cannot read to hash it (" +
                                        std::strerror(errno) + ")");
  };
  Sha256 h(detail::Sha256Engine::kAuto);
  // Sequential read-ahead, into a buffer of 128 KiB: it stays in the cache
  // between the read and the hash, and its 32 pages are all a read faults in
  // (a first touch costs 10-15 us on the development VM: a 1 MiB buffer cost
  // 7.5 ms of a 7 MB file's 1.1 ms). Mapping the file instead (8 MiB
  // windows, MAP_POPULATE) cost 2.6 us a page: 110 ms more for 173 MB.
  posix_fadvise(fd, 0, 0, POSIX_FADV_SEQUENTIAL);
  constexpr size_t kBuffer = size_t{128} << 10;
  const std::unique_ptr<char[]> buffer(new char[kBuffer]);
  while (true) {
    const ssize_t n = read(fd, buffer.get(), kBuffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw unreadable();
    if (n == 0) break;
    h.Update(buffer.get(), static_cast<size_t>(n));
  }
  return h.HexDigest();
}

}  // namespace calib::io
