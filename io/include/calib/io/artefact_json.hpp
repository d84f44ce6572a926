// The artefact file (JSON, schema_version 1) of DESIGN section 8.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

#include "calib/artefact.hpp"
#include "calib/definitions/artefact_reader.hpp"

namespace calib::io {

using calib::kArtefactSchema;
using calib::kArtefactSchemaVersion;

nlohmann::json ArtefactToJson(const Artefact& a);

// Parses and checks an artefact with the one parser
// (calib/definitions/artefact_reader.hpp). `source` names the file in
// messages. Errors are kInvalidData.
Artefact ArtefactFromJson(const nlohmann::json& j, const std::string& source);

// Atomic write (temporary file, then rename).
void WriteArtefact(const std::filesystem::path& path, const Artefact& a);
Artefact ReadArtefact(const std::filesystem::path& path);

}  // namespace calib::io
