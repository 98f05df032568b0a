// weights_format/manifest.cpp — manifest.json parsing/validation/writing and WeightsFile (a weights
// folder or .npz opened lazily, validated against an expected tensor list).
#include "weights_format/manifest.h"

#include <unistd.h>

#include <filesystem>
#include <system_error>

#include "weights_format/file_io.h"

namespace stacom::wf {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr uint64_t kMaxManifestBytes = 16u << 20;  // a manifest is a few kB; 16 MiB is already absurd
constexpr int kMaxJsonDepth = 64;

bool dtype_compatible(DType expected, DType stored) {
  // float32 is the reference dtype; half-precision storage is widened on load (docs/ARCHITECTURE.md §4).
  return expected == stored || (expected == DType::f32 && (stored == DType::f16 || stored == DType::bf16));
}

// Deepest bracket nesting of a JSON text (strings skipped), computed before parsing so that hostile
// input cannot make the parser or the destructor of the DOM recurse deeply.
int json_depth(const std::string& text) {
  int depth = 0, max_depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '{' || c == '[') {
      max_depth = std::max(max_depth, ++depth);
    } else if (c == '}' || c == ']') {
      --depth;
    }
  }
  return max_depth;
}

std::vector<int64_t> parse_shape(const json& j, const std::string& file, const std::string& field) {
  if (!j.is_array()) throw FormatError(file, field, "expected an array of non-negative integers");
  if (j.size() > 64) throw FormatError(file, field, "more than 64 dimensions");
  std::vector<int64_t> shape;
  uint64_t numel = 1;
  for (const json& d : j) {
    if (!d.is_number_integer()) throw FormatError(file, field, "expected integers, got " + d.dump());
    if (d.is_number_unsigned() ? d.get<uint64_t>() > (uint64_t(1) << 62)
                               : (d.get<int64_t>() < 0 || d.get<int64_t>() > (int64_t(1) << 62)))
      throw FormatError(file, field, "extent " + d.dump() + " is negative or larger than 2^62");
    shape.push_back(d.get<int64_t>());
    if (__builtin_mul_overflow(numel, uint64_t(shape.back()), &numel) || numel > (uint64_t(1) << 62))
      throw FormatError(file, field, "element count overflows");
  }
  return shape;
}

std::string shape_text(const std::vector<int64_t>& shape) {
  NpyArray a;
  a.shape = shape;
  return a.shape_str();
}

const json* member(const json& obj, const char* key) {
  const auto it = obj.find(key);
  return it == obj.end() ? nullptr : &*it;
}

}  // namespace

std::string spec_str(const TensorSpec& s) { return std::string(dtype_name(s.dtype)) + " " + shape_text(s.shape); }

const TensorSpec* Manifest::find(const std::string& name) const {
  for (const TensorSpec& t : tensors)
    if (t.name == name) return &t;
  return nullptr;
}

void check_tensor_name(const std::string& name, const std::string& file) {
  const std::string field = "tensors[" + name + "].name";
  if (name.empty()) throw FormatError(file, "tensors[].name", "empty tensor name");
  if (name.size() > 1000) throw FormatError(file, field, "longer than 1000 bytes");
  if (name.find('/') != std::string::npos || name.find('\\') != std::string::npos ||
      name.find('\0') != std::string::npos)
    throw FormatError(file, field, "a tensor name cannot contain '/', '\\' or NUL (it is a file name)");
  if (name[0] == '.') throw FormatError(file, field, "a tensor name cannot start with '.'");
  if (name == kManifestEntry) throw FormatError(file, field, "'manifest.json' is reserved for the manifest");
}

Manifest parse_manifest(const std::string& text, const std::string& file) {
  if (text.size() > kMaxManifestBytes) throw FormatError(file, "manifest.json", "larger than 16 MiB");
  if (json_depth(text) > kMaxJsonDepth) throw FormatError(file, "manifest.json", "nested deeper than 64 levels");
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw FormatError(file, "manifest.json", std::string("invalid JSON: ") + e.what());
  }
  if (!j.is_object()) throw FormatError(file, "manifest.json", "the top level must be a JSON object");
  static const char* const kKeys[] = {"format", "format_version", "architecture", "config", "normalisation",
                                      "bps",    "tensors",        "provenance"};
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (const char* k : kKeys) known = known || it.key() == k;
    if (!known)
      throw FormatError(file, it.key(),
                        "unknown manifest key (expected one of format, format_version, architecture, config, "
                        "normalisation, bps, tensors, provenance)");
  }
  Manifest m;
  const json* format = member(j, "format");
  if (!format || !format->is_string())
    throw FormatError(file, "format", std::string("missing or not a string (expected \"") + kFormatName + "\")");
  if (format->get<std::string>() != kFormatName)
    throw FormatError(file, "format", "is \"" + format->get<std::string>() + "\", expected \"" + kFormatName + "\"");
  m.format = format->get<std::string>();
  const json* version = member(j, "format_version");
  if (!version || !version->is_number_integer()) throw FormatError(file, "format_version", "missing or not an integer");
  if (version->get<int64_t>() < 1 || version->get<int64_t>() > kFormatVersion)
    throw FormatError(file, "format_version",
                      "is " + version->dump() + ", this build reads version 1 to " + std::to_string(kFormatVersion));
  m.format_version = int(version->get<int64_t>());
  const json* arch = member(j, "architecture");
  if (!arch || !arch->is_string() || arch->get<std::string>().empty())
    throw FormatError(file, "architecture", "missing or not a non-empty string");
  m.architecture = arch->get<std::string>();
  if (const json* c = member(j, "config")) {
    if (!c->is_object()) throw FormatError(file, "config", "must be a JSON object");
    m.config = *c;
  }
  if (const json* p = member(j, "provenance")) {
    if (!p->is_object()) throw FormatError(file, "provenance", "must be a JSON object");
    m.provenance = *p;
  }
  const json* tensors = member(j, "tensors");
  if (!tensors || !tensors->is_array()) throw FormatError(file, "tensors", "missing or not an array");
  for (size_t i = 0; i < tensors->size(); ++i) {
    const json& t = (*tensors)[i];
    const std::string where = "tensors[" + std::to_string(i) + "]";
    if (!t.is_object()) throw FormatError(file, where, "must be an object {name, shape, dtype}");
    for (auto it = t.begin(); it != t.end(); ++it)
      if (it.key() != "name" && it.key() != "shape" && it.key() != "dtype")
        throw FormatError(file, where + "." + it.key(), "unknown key (expected name, shape, dtype)");
    const json* name = member(t, "name");
    if (!name || !name->is_string()) throw FormatError(file, where + ".name", "missing or not a string");
    TensorSpec s;
    s.name = name->get<std::string>();
    check_tensor_name(s.name, file);
    const json* shape = member(t, "shape");
    if (!shape) throw FormatError(file, "tensors[" + s.name + "].shape", "missing");
    s.shape = parse_shape(*shape, file, "tensors[" + s.name + "].shape");
    const json* dtype = member(t, "dtype");
    if (!dtype || !dtype->is_string())
      throw FormatError(file, "tensors[" + s.name + "].dtype", "missing or not a string");
    try {
      s.dtype = dtype_from_name(dtype->get<std::string>());
    } catch (const std::invalid_argument&) {
      throw FormatError(file, "tensors[" + s.name + "].dtype",
                        "unknown dtype \"" + dtype->get<std::string>() +
                            "\" (expected float32, float64, float16, bfloat16, int32, int64, uint8, uint16, bool)");
    }
    if (m.find(s.name)) throw FormatError(file, "tensors[" + s.name + "].name", "listed twice");
    m.tensors.push_back(std::move(s));
  }
  // normalisation / bps: objects (or null) whose tensor references must be listed tensors.
  auto check_refs = [&](const char* key, std::initializer_list<const char*> ref_keys) -> json {
    const json* v = member(j, key);
    if (!v || v->is_null()) return nullptr;
    if (!v->is_object()) throw FormatError(file, key, "must be a JSON object or null");
    for (const char* r : ref_keys) {
      const json* ref = member(*v, r);
      if (!ref) continue;
      if (!ref->is_string()) throw FormatError(file, std::string(key) + "." + r, "must be a tensor name (string)");
      if (!m.find(ref->get<std::string>()))
        throw FormatError(file, std::string(key) + "." + r,
                          "names tensor \"" + ref->get<std::string>() + "\", which is not in the tensor list");
    }
    return *v;
  };
  m.normalisation = check_refs("normalisation", {"mean", "std"});
  m.bps = check_refs("bps", {"basis"});
  return m;
}

std::string manifest_to_json(const Manifest& m) {
  // nlohmann's ordered_json keeps insertion order, so the file reads in schema order.
  nlohmann::ordered_json j;
  j["format"] = m.format;
  j["format_version"] = m.format_version;
  j["architecture"] = m.architecture;
  j["config"] = nlohmann::ordered_json::parse(m.config.dump());
  j["normalisation"] = nlohmann::ordered_json::parse(m.normalisation.dump());
  j["bps"] = nlohmann::ordered_json::parse(m.bps.dump());
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const TensorSpec& t : m.tensors) {
    nlohmann::ordered_json e;
    e["name"] = t.name;
    e["shape"] = t.shape;
    e["dtype"] = dtype_name(t.dtype);
    list.push_back(std::move(e));
  }
  j["tensors"] = std::move(list);
  j["provenance"] = nlohmann::ordered_json::parse(m.provenance.dump());
  return j.dump(1) + "\n";
}

// ---------------------------------------------------------------- WeightsFile

struct WeightsFile::Impl {
  std::string path;
  bool npz = false;
  ReadLimits limits;
  Manifest manifest;
  std::optional<NpzReader> archive;  // when npz

  std::string tensor_file(const std::string& name) const { return (fs::path(path) / (name + ".npy")).string(); }
  bool stored(const std::string& name) const {
    if (npz) return archive->has(name);
    std::error_code ec;
    return fs::is_regular_file(tensor_file(name), ec);
  }
};

WeightsFile::WeightsFile(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
WeightsFile::~WeightsFile() = default;
WeightsFile::WeightsFile(WeightsFile&&) noexcept = default;
WeightsFile& WeightsFile::operator=(WeightsFile&&) noexcept = default;

WeightsFile WeightsFile::open(const std::string& path, const ReadLimits& limits) {
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->limits = limits;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    const std::string mpath = (fs::path(path) / kManifestEntry).string();
    if (!fs::exists(mpath, ec))
      throw FormatError(path, "manifest.json", "missing: a weights folder needs manifest.json");
    const std::vector<uint8_t> text = read_file(mpath, kMaxManifestBytes);
    impl->manifest = parse_manifest(std::string(text.begin(), text.end()), mpath);
  } else if (fs::is_regular_file(path, ec)) {
    impl->npz = true;
    impl->archive.emplace(path, limits);
    read_npz_manifest(*impl);
  } else {
    throw FormatError(path, "file", "does not exist (expected a weights folder or .npz)");
  }
  return WeightsFile(std::move(impl));
}

WeightsFile WeightsFile::open_memory(std::vector<uint8_t> npz_bytes, const std::string& name, const ReadLimits& limits) {
  auto impl = std::make_unique<Impl>();
  impl->path = name;
  impl->limits = limits;
  impl->npz = true;
  impl->archive.emplace(open_npz_memory(std::move(npz_bytes), name, limits));
  read_npz_manifest(*impl);
  return WeightsFile(std::move(impl));
}

void WeightsFile::read_npz_manifest(Impl& impl) {
  const std::string& path = impl.path;
  if (!impl.archive->has(kManifestEntry))
    throw FormatError(path, "manifest.json", "missing: a weights .npz needs a 'manifest.json' entry (uint8 array)");
  if (impl.archive->entry_size(kManifestEntry) > kMaxManifestBytes + 4096)
    throw FormatError(path, "manifest.json", "entry larger than 16 MiB");
  const NpyArray text = impl.archive->read(kManifestEntry);
  if (text.dtype != DType::u8 || text.shape.size() != 1)
    throw FormatError(path, "manifest.json",
                      std::string("entry must be a 1-D uint8 array of UTF-8 bytes, got ") + dtype_name(text.dtype) +
                          " " + text.shape_str());
  impl.manifest = parse_manifest(std::string(text.bytes.begin(), text.bytes.end()), path + ":manifest.json");
}

const std::string& WeightsFile::path() const { return impl_->path; }
bool WeightsFile::is_npz() const { return impl_->npz; }
const Manifest& WeightsFile::manifest() const { return impl_->manifest; }
bool WeightsFile::has(const std::string& name) const { return impl_->manifest.find(name) != nullptr; }

NpyArray WeightsFile::read(const std::string& name) const {
  const TensorSpec* spec = impl_->manifest.find(name);
  if (!spec) throw FormatError(impl_->path, name, "tensor not listed in the manifest");
  if (!impl_->stored(name))
    throw FormatError(impl_->path, name,
                      std::string("listed in the manifest but its ") + (impl_->npz ? "entry" : "file") + " '" + name +
                          ".npy' is missing");
  NpyArray a = impl_->npz ? impl_->archive->read(name) : read_npy(impl_->tensor_file(name), impl_->limits);
  if (spec->dtype == DType::bf16 && a.dtype == DType::u16) a.reinterpret_bf16();
  if (a.dtype != spec->dtype || a.shape != spec->shape)
    throw FormatError(
        impl_->path, name,
        "the manifest says " + spec_str(*spec) + ", the stored array is " + dtype_name(a.dtype) + " " + a.shape_str());
  return a;
}

Tensor WeightsFile::load(const std::string& name) const { return read(name).to_tensor(impl_->path, name); }

void WeightsFile::validate(const std::vector<TensorSpec>& expected) const {
  for (const TensorSpec& e : expected) {
    const TensorSpec* got = impl_->manifest.find(e.name);
    if (!got) throw FormatError(impl_->path, e.name, "missing tensor (expected " + spec_str(e) + ")");
    if (got->shape != e.shape)
      throw FormatError(impl_->path, e.name,
                        "wrong shape: expected " + shape_text(e.shape) + ", got " + shape_text(got->shape));
    if (!dtype_compatible(e.dtype, got->dtype))
      throw FormatError(
          impl_->path, e.name,
          std::string("wrong dtype: expected ") + dtype_name(e.dtype) + ", got " + dtype_name(got->dtype));
    if (!impl_->stored(e.name))
      throw FormatError(impl_->path, e.name,
                        std::string("missing tensor: listed in the manifest but its ") +
                            (impl_->npz ? "entry" : "file") + " '" + e.name + ".npy' is absent");
  }
}

void WeightsFile::verify_storage() const {
  for (const TensorSpec& t : impl_->manifest.tensors) (void)read(t.name);
}

// ---------------------------------------------------------------- writer

void write_weights(const std::string& path, Manifest manifest, const NamedArrays& tensors, bool as_npz, bool compress) {
  manifest.tensors.clear();
  for (const auto& [name, array] : tensors) {
    check_tensor_name(name, path);
    if (manifest.find(name)) throw FormatError(path, name, "tensor given twice");
    manifest.tensors.push_back({name, array.shape, array.dtype});
  }
  if (manifest.architecture.empty()) throw FormatError(path, "architecture", "must not be empty");
  const std::string text = manifest_to_json(manifest);
  (void)parse_manifest(text, path);  // never write a manifest our own reader would reject
  if (as_npz) {
    std::map<std::string, NpyArray> entries;
    for (const auto& [name, array] : tensors) entries[name] = array;
    entries[kManifestEntry] =
        NpyArray::from_uint8(reinterpret_cast<const uint8_t*>(text.data()), {int64_t(text.size())});
    write_npz(path, entries, compress);
    return;
  }
  // Folder: build it under a temporary name beside the target, then swap it into place.
  std::error_code ec;
  const fs::path target(path);
  const std::string pid = std::to_string(static_cast<long>(::getpid()));
  const fs::path tmp = target.string() + ".tmp." + pid;
  if (fs::exists(target, ec) && !(fs::is_directory(target, ec) && fs::exists(target / kManifestEntry, ec)))
    throw FormatError(path, "write", "exists and is not a weights folder; refusing to replace it");
  fs::remove_all(tmp, ec);
  if (!fs::create_directories(tmp, ec))
    throw FormatError(path, "write", "cannot create '" + tmp.string() + "': " + ec.message());
  try {
    for (const auto& [name, array] : tensors) write_npy((tmp / (name + ".npy")).string(), array);
    write_file_atomic((tmp / kManifestEntry).string(), reinterpret_cast<const uint8_t*>(text.data()), text.size());
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  const fs::path old = target.string() + ".old." + pid;
  const bool replace = fs::exists(target, ec);
  if (replace) {
    fs::rename(target, old, ec);
    if (ec) {
      fs::remove_all(tmp, ec);
      throw FormatError(path, "write", "cannot move the existing folder aside: " + ec.message());
    }
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    const std::string why = ec.message();
    if (replace) fs::rename(old, target, ec);
    fs::remove_all(tmp, ec);
    throw FormatError(path, "write", "cannot rename the temporary folder into place: " + why);
  }
  if (replace) fs::remove_all(old, ec);
}

}  // namespace stacom::wf
