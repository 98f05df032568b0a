// tests/output/gltf_validator.cpp — see gltf_validator.h.
#include "tests/output/gltf_validator.h"

#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace stacom::test {

std::vector<nlohmann::json> run_gltf_validator(const std::vector<std::string>& files) {
  if (std::system("node --version > /dev/null 2>&1") != 0) {
    std::fprintf(stderr, "SKIP: node not found; install nodejs (scripts/install-deps.sh)\n");
    return {};
  }
  const char* env_dir = std::getenv("STACOM_GLTF_VALIDATOR_DIR");
  const std::string dir = env_dir ? env_dir : std::string(STACOM_SOURCE_DIR) + "/build-cache/gltf-validator";
  if (!std::filesystem::exists(dir + "/node_modules/gltf-validator/package.json")) {
    std::fprintf(stderr, "SKIP: gltf-validator not found in %s; run scripts/install-gltf-validator.sh\n", dir.c_str());
    return {};
  }
  std::string command = "node '" + std::string(STACOM_SOURCE_DIR) + "/tests/output/validate_gltf.mjs' '" + dir + "'";
  for (const auto& f : files) command += " '" + f + "'";
  std::FILE* pipe = popen(command.c_str(), "r");
  REQUIRE(pipe != nullptr);
  std::string text;
  char buffer[4096];
  size_t got;
  while ((got = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) text.append(buffer, got);
  const int status = pclose(pipe);
  INFO("validator output: " << text);
  REQUIRE(status == 0);
  std::vector<nlohmann::json> reports;
  size_t begin = 0;
  while (begin < text.size()) {
    const size_t end = text.find('\n', begin);
    const std::string line = text.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
    if (!line.empty()) reports.push_back(nlohmann::json::parse(line));
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  REQUIRE(reports.size() == files.size());
  return reports;
}

ValidatorRun run_gltf_validator(const std::string& file) {
  ValidatorRun run;
  auto reports = run_gltf_validator(std::vector<std::string>{file});
  if (reports.empty()) return run;
  run.report = std::move(reports[0]);
  run.ran = true;
  return run;
}

void print_validator_issues(const std::string& label, const nlohmann::json& report) {
  const auto& issues = report["issues"];
  std::fprintf(stderr, "glTF validator on %s: %d errors, %d warnings, %d infos, %d hints\n", label.c_str(),
               issues["numErrors"].get<int>(), issues["numWarnings"].get<int>(), issues["numInfos"].get<int>(),
               issues["numHints"].get<int>());
  for (const auto& m : issues["messages"])
    std::fprintf(stderr, "  [severity %d] %s %s: %s\n", m["severity"].get<int>(), m["code"].get<std::string>().c_str(),
                 m.value("pointer", std::string("")).c_str(), m["message"].get<std::string>().c_str());
}

}  // namespace stacom::test
