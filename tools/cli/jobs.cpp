// tools/cli/jobs.cpp — reading the job file of `stacom generate --jobs` (see jobs.h).
#include "tools/cli/jobs.h"

#include <filesystem>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

namespace stacom::cli {

namespace fs = std::filesystem;

namespace {

// One line's object → Job; throws std::runtime_error with the message for the report.
Job parse_job(const nlohmann::json& j, const fs::path& base) {
  if (!j.is_object()) throw std::runtime_error("expected a JSON object");
  static const std::set<std::string> known = {"out",        "mesh",     "trajectory", "scale",
                                              "affordance", "contacts", "seed",       "batch"};
  for (const auto& [key, value] : j.items())
    if (!known.count(key)) throw std::runtime_error("unknown key \"" + key + "\"");
  const auto path = [&](const char* key) -> std::string {
    if (!j.contains(key)) return {};
    if (!j[key].is_string() || j[key].get<std::string>().empty())
      throw std::runtime_error(std::string("\"") + key + "\": expected a non-empty path string");
    const fs::path p = j[key].get<std::string>();
    return (p.is_absolute() ? p : base / p).lexically_normal().string();
  };
  Job job;
  job.out = path("out");
  if (job.out.empty()) throw std::runtime_error("\"out\" (the output folder) is required");
  job.files.mesh = path("mesh");
  job.files.trajectory = path("trajectory");
  job.files.affordance = path("affordance");
  job.files.contacts = path("contacts");
  if (job.files.mesh.empty() != job.files.trajectory.empty())
    throw std::runtime_error("\"mesh\" and \"trajectory\" go together (neither: the embedded default object)");
  if (job.files.mesh.empty() && (!job.files.affordance.empty() || !job.files.contacts.empty()))
    throw std::runtime_error("\"affordance\" and \"contacts\" need \"mesh\" and \"trajectory\"");
  if (j.contains("scale")) {
    if (!j["scale"].is_number() || !(j["scale"].get<double>() > 0))
      throw std::runtime_error("\"scale\": expected a number > 0");
    job.files.mesh_scale = j["scale"].get<double>();
  }
  if (j.contains("seed")) {
    if (!j["seed"].is_number_unsigned()) throw std::runtime_error("\"seed\": expected an integer >= 0");
    job.seed = j["seed"].get<uint64_t>();
  }
  if (j.contains("batch")) {
    if (!j["batch"].is_number_integer() || j["batch"].get<int64_t>() < 1 || j["batch"].get<int64_t>() > 1024)
      throw std::runtime_error("\"batch\": expected an integer in 1..1024");
    job.samples = j["batch"].get<int>();
  }
  return job;
}

}  // namespace

std::vector<JobLine> read_jobs(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot read the job file");
  const fs::path base = fs::absolute(fs::path(path)).parent_path();
  std::vector<JobLine> jobs;
  std::string text;
  for (int line = 1; std::getline(in, text); ++line) {
    const size_t first = text.find_first_not_of(" \t\r");
    if (first == std::string::npos || text[first] == '#') continue;
    JobLine j;
    j.line = line;
    j.index = int(jobs.size());
    try {
      j.job = parse_job(nlohmann::json::parse(text), base);
    } catch (const nlohmann::json::exception& e) {
      j.error = std::string("not valid JSON: ") + e.what();
    } catch (const std::exception& e) {
      j.error = e.what();
    }
    jobs.push_back(std::move(j));
  }
  return jobs;
}

bool outputs_exist(const std::string& folder) {
  std::error_code ec;
  for (const char* name : {"motion.npz", "scene.glb", "preview.png"})
    if (!fs::is_regular_file(fs::path(folder) / name, ec)) return false;
  return true;
}

}  // namespace stacom::cli
