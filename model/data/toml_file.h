#pragma once
// A TOML file (configs, bars) read as JSON, so its keys are checked and its values read with the
// same code as the manifests.
#include <string>

#include <nlohmann/json.hpp>

namespace motion {

// Throws NotFound for a file that cannot be opened, ParseError "path:line: what" for bad TOML.
nlohmann::json read_toml_file(const std::string& path);

}  // namespace motion
