// SHA-256 of a file, so that artefacts and metrics name the exact input.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace calib::io {

// Lower-case hex digest of `bytes`.
std::string Sha256Hex(std::string_view bytes);

// Lower-case hex digest of the file's contents, read in blocks.
std::string Sha256OfFile(const std::filesystem::path& path);

}  // namespace calib::io
