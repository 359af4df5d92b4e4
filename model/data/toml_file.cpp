#include "model/data/toml_file.h"

#include <fstream>
#include <sstream>

#include <toml++/toml.h>

#include "model/data/error.h"

namespace motion {

nlohmann::json read_toml_file(const std::string& path) {
  if (!std::ifstream(path)) throw NotFound(path + ": cannot open file");
  toml::table table;
  try {
    table = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << path << ":" << e.source().begin.line << ": " << e.description();
    throw ParseError(os.str());
  } catch (const std::exception& e) {
    throw NotFound(path + ": " + e.what());
  }
  std::ostringstream os;
  os << toml::json_formatter{table};
  return nlohmann::json::parse(os.str());
}

}  // namespace motion
