// Outputs are never half-written: they are produced under a temporary name
// in the destination folder and renamed into place once complete.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

namespace calib::io {

// Calls write(temporary_path), then renames the temporary file to `path`.
// If write throws, the temporary file is removed and the exception
// propagates; `path` is left as it was.
void WriteAtomically(const std::filesystem::path& path,
                     const std::function<void(const std::filesystem::path&)>& write);

// Writes `text` to `path` atomically.
void WriteTextAtomically(const std::filesystem::path& path, const std::string& text);

}  // namespace calib::io
