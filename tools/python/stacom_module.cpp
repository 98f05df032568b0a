// tools/python/stacom_module.cpp — the `stacom` Python module (pybind11): a thin user of engine/stacom.h, like the
// command-line tool. No PyTorch; NumPy arrays in and out.
//
//   import stacom
//   engine = stacom.Engine.load()                               # the embedded defaults; keywords name files
//   g = engine.generate("box.obj", "traj.npy", seed=3)          # or a (T, 4, 4) array as the trajectory
//   g["joints"].shape                                           # (S, 2, T, 55, 3): the motion.npz keys
//   engine.write_outputs(g, "out")                              # motion.npz, scene.glb, preview.png
//
// The GIL is released while the engine generates and writes. Errors are exceptions carrying the engine's one-line
// messages: stacom.InputError (a ValueError: bad input files, arrays or options) and stacom.OutputError (an
// OSError: an output could not be written).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstring>
#include <iterator>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/stacom.h"
#include "engine/version.h"
#include "weights_format/npy.h"

namespace py = pybind11;
using namespace stacom;

namespace {

// A generation with the object it was made for (write_outputs needs both).
struct PyGeneration {
  Generation generation;
  std::shared_ptr<const ObjectInput> object;
};

py::array_t<float> float_array(const std::vector<float>& values, std::vector<py::ssize_t> shape) {
  py::array_t<float> a(shape);
  std::memcpy(a.mutable_data(), values.data(), values.size() * sizeof(float));
  return a;
}

const char* const kMotionKeys[] = {"global_orient", "body_pose", "betas", "transl", "joints", "valid",
                                   "object_poses", "contact_points", "contact_valid", "meta"};

// One motion.npz key as a NumPy array (README: motion.npz; "meta" as a dict), or None for an unknown key.
py::object motion_array(const output::MotionFile& m, const std::string& key) {
  const py::ssize_t S = m.samples, T = m.frames, P = output::kMotionPersons;
  if (key == "global_orient") return float_array(m.global_orient, {S, P, T, 3});
  if (key == "body_pose") return float_array(m.body_pose, {S, P, T, output::kBodyPoseJoints, 3});
  if (key == "betas") return float_array(m.betas, {S, P, output::kMotionBetas});
  if (key == "transl") return float_array(m.transl, {S, P, T, 3});
  if (key == "joints") return float_array(m.joints, {S, P, T, output::kMotionJoints, 3});
  if (key == "object_poses") return float_array(m.object_poses, {T, 4, 4});
  if (key == "contact_points") return float_array(m.contact_points, {S, T, P, output::kHands, 3});
  if (key == "contact_valid") return float_array(m.contact_valid, {S, T, P, output::kHands});
  if (key == "valid") {
    py::array_t<uint8_t> valid(T);
    std::memcpy(valid.mutable_data(), m.valid.data(), m.valid.size());
    return valid;
  }
  if (key == "meta") return py::module_::import("json").attr("loads")(m.meta_json);
  return py::none();
}

py::dict motion_arrays(const output::MotionFile& m) {
  py::dict d;
  for (const char* key : kMotionKeys) d[key] = motion_array(m, key);
  return d;
}

// A path argument: None, a str or an os.PathLike (pathlib.Path); `what` names it in the error.
std::optional<std::string> path_of(const py::object& o, const char* what) {
  if (o.is_none()) return std::nullopt;
  if (py::isinstance<py::str>(o) || py::hasattr(o, "__fspath__"))
    return py::str(py::module_::import("os").attr("fspath")(o)).cast<std::string>();
  throw InputError(std::string(what) + ": expected a path (str or os.PathLike)");
}

// The object: a mesh file and a trajectory (a file, or an array (T, 4, 4) / (T, 16) world-from-object), or
// neither (the embedded default box and lift-and-carry).
std::shared_ptr<const ObjectInput> make_object(const py::object& mesh_arg, const py::object& trajectory, double scale,
                                               const py::object& affordance_arg, const py::object& contacts_arg) {
  const std::optional<std::string> mesh = path_of(mesh_arg, "mesh"), affordance = path_of(affordance_arg, "affordance"),
                                   contacts = path_of(contacts_arg, "contacts");
  if (!mesh && trajectory.is_none()) {
    if (affordance || contacts) throw InputError("affordance and contacts need a mesh and a trajectory");
    return std::make_shared<const ObjectInput>(default_object());
  }
  if (!mesh || trajectory.is_none()) throw InputError("mesh and trajectory go together (neither: the default box)");
  ObjectFiles files;
  files.mesh = *mesh;
  files.mesh_scale = scale;
  files.affordance = affordance.value_or("");
  files.contacts = contacts.value_or("");
  if (py::isinstance<py::str>(trajectory) || py::hasattr(trajectory, "__fspath__")) {
    files.trajectory = *path_of(trajectory, "trajectory");
    return std::make_shared<const ObjectInput>(load_object(files));
  }
  const auto poses = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(trajectory);
  if (!poses) throw InputError("trajectory: expected a path or a float array (T, 4, 4) / (T, 16)");
  const bool matrices = poses.ndim() == 3 && poses.shape(1) == 4 && poses.shape(2) == 4;
  const bool rows = poses.ndim() == 2 && poses.shape(1) == 16;
  if (!(matrices || rows) || poses.shape(0) < 1)
    throw InputError("trajectory: expected an array of shape (T, 4, 4) or (T, 16)");
  return std::make_shared<const ObjectInput>(load_object(files, poses.data(), poses.shape(0)));
}

}  // namespace

PYBIND11_MODULE(stacom, m) {
  m.doc() = "stacom.cpp: two people carrying an object along its trajectory (StaCOM), a native CPU engine";
  m.attr("__version__") = stacom::version();
  static py::exception<InputError> input_error(m, "InputError", PyExc_ValueError);
  static py::exception<OutputError> output_error(m, "OutputError", PyExc_OSError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const wf::FormatError& e) {
      input_error(e.what());
    } catch (const InputError& e) {
      input_error(e.what());
    } catch (const OutputError& e) {
      output_error(e.what());
    }
  });

  py::class_<PyGeneration>(m, "Generation", "A generated motion: the motion.npz keys as NumPy arrays (g[key])")
      .def("__getitem__",
           [](const PyGeneration& g, const std::string& key) {
             py::object a = motion_array(g.generation.motion, key);
             if (a.is_none()) throw py::key_error(key);
             return a;
           })
      .def("keys", [](const PyGeneration&) { return std::vector<std::string>(std::begin(kMotionKeys), std::end(kMotionKeys)); })
      .def_property_readonly("arrays", [](const PyGeneration& g) { return motion_arrays(g.generation.motion); },
                             "every motion.npz key as a dict of NumPy arrays (meta as a dict)")
      .def_property_readonly("log", [](const PyGeneration& g) { return g.generation.log; })
      .def_property_readonly("frames", [](const PyGeneration& g) { return g.generation.motion.frames; })
      .def_property_readonly("samples", [](const PyGeneration& g) { return g.generation.motion.samples; });

  py::class_<Engine>(m, "Engine", "The loaded models; generate() many times")
      .def_static(
          "load",
          [](const std::string& motion_weights, const std::string& contact_weights, const std::string& body_model,
             const std::string& halpe_regressor, const std::string& body_disc_weights,
             const std::string& interaction_disc_weights) {
            EngineOptions o{motion_weights, contact_weights, body_disc_weights, interaction_disc_weights, body_model,
                            halpe_regressor};
            py::gil_scoped_release release;
            return std::make_unique<Engine>(Engine::load(o));
          },
          py::kw_only(), py::arg("motion_weights") = "", py::arg("contact_weights") = "", py::arg("body_model") = "",
          py::arg("halpe_regressor") = "", py::arg("body_disc_weights") = "",
          py::arg("interaction_disc_weights") = "",
          "Loads the models once (empty: the embedded defaults trained on procedural data; docs/TRAINING.md)")
      .def_property_readonly("description", &Engine::description, "what load() used, one line each")
      .def(
          "generate",
          [](const Engine& e, const py::object& mesh, const py::object& trajectory, uint64_t seed, int samples,
             int steps, double scale, const py::object& affordance, const py::object& contacts, float contact_guidance,
             float smooth_guidance,
             float prior_guidance, int window_overlap, bool first_window, const std::string& physics) {
            auto result = std::make_unique<PyGeneration>();
            result->object = make_object(mesh, trajectory, scale, affordance, contacts);
            GenerateOptions o;
            o.seed = seed;
            o.samples = samples;
            o.steps = steps;
            o.contact_guidance = contact_guidance;
            o.smooth_guidance = smooth_guidance;
            o.prior_guidance = prior_guidance;
            o.window_overlap = window_overlap;
            o.first_window_only = first_window;
            o.physics.preset = physics;
            py::gil_scoped_release release;
            result->generation = e.generate(*result->object, o);
            return result;
          },
          py::arg("mesh") = py::none(), py::arg("trajectory") = py::none(), py::kw_only(), py::arg("seed") = 1,
          py::arg("samples") = 1, py::arg("steps") = 0, py::arg("scale") = 1.0, py::arg("affordance") = py::none(),
          py::arg("contacts") = py::none(), py::arg("contact_guidance") = -1.f, py::arg("smooth_guidance") = -1.f,
          py::arg("prior_guidance") = -1.f, py::arg("window_overlap") = 32, py::arg("first_window") = false,
          py::arg("physics") = "",
          "Two people carrying the object along its trajectory (a path or a (T, 4, 4) array); no mesh and no "
          "trajectory: the embedded default box. Guidance weights < 0 take the weights' manifest; physics: '', "
          "'release' or 'paper'")
      .def(
          "write_outputs",
          [](const Engine& e, const PyGeneration& g, const std::string& folder) {
            py::gil_scoped_release release;
            e.write_outputs(g.generation, *g.object, folder);
          },
          py::arg("generation"), py::arg("folder"),
          "motion.npz, scene.glb and preview.png into folder (all or none)");
}
