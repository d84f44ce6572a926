// SHA-256 compression with the x86 SHA extensions (SHA-NI), chosen at run
// time: without libcrypto's loading (4-5 ms of a process, docs/choices.md,
// "SHA-256 on the SHA extensions"), at its speed. Where the CPU has no SHA
// extensions, Sha256 in sha256.cpp uses libcrypto as before.
#pragma once

#include <cstddef>
#include <cstdint>

namespace calib::io::detail {

// True when this CPU runs ShaNiCompress (SHA, SSSE3 and SSE4.1).
bool CpuHasShaNi();

// Runs the SHA-256 compression function over `blocks` 64-byte blocks at
// `data`, updating `state` (h0..h7). Only where CpuHasShaNi().
void ShaNiCompress(std::uint32_t state[8], const unsigned char* data, std::size_t blocks);

}  // namespace calib::io::detail
