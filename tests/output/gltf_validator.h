// tests/output/gltf_validator.h — runs Khronos' glTF validator (npm gltf-validator, through node and
// tests/output/validate_gltf.mjs) on a file and returns its JSON report. The package is looked up in
// $STACOM_GLTF_VALIDATOR_DIR, else in <repo>/build-cache/gltf-validator (scripts/install-gltf-validator.sh).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace stacom::test {

struct ValidatorRun {
  bool ran = false;  // false (and a SKIP line printed) when node or the package is missing
  nlohmann::json report;
};
ValidatorRun run_gltf_validator(const std::string& file);
// Several files in one node process; reports in the order of the files (empty when it did not run).
std::vector<nlohmann::json> run_gltf_validator(const std::vector<std::string>& files);
// Prints the counts and every message of a report to stderr.
void print_validator_issues(const std::string& label, const nlohmann::json& report);

}  // namespace stacom::test
