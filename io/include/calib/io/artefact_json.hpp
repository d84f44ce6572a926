// The artefact file (JSON, schema_version 1) of DESIGN section 8.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

#include "calib/artefact.hpp"

namespace calib::io {

inline constexpr const char* kArtefactSchema = "calib.artefact";
inline constexpr int kArtefactSchemaVersion = 1;

nlohmann::json ArtefactToJson(const Artefact& a);

// Parses and checks an artefact: schema, version (newer is rejected), task,
// method, scope, and every fit's parameters, maps and density statistics.
// `source` names the file in messages. Errors are kInvalidData.
Artefact ArtefactFromJson(const nlohmann::json& j, const std::string& source);

// Atomic write (temporary file, then rename).
void WriteArtefact(const std::filesystem::path& path, const Artefact& a);
Artefact ReadArtefact(const std::filesystem::path& path);

}  // namespace calib::io
