// The Python module hetsim: a Simulation from a scene file or a dict, stepped
// with the GIL released, its particles as read-only NumPy views, the CLI's
// outputs and its errors as exceptions with the CLI's messages (README.md,
// "Python"; the tests are python/tests/).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "apps/checkpoint_file.h"
#include "apps/output.h"
#include "apps/output_file.h"
#include "apps/vtk_output.h"
#include "hetsim/checkpoint.h"
#include "hetsim/simulation.h"
#include "host/cl_runtime.h"
#include "host/errors.h"
#include "host/step_types.h"

namespace py = pybind11;

namespace {

using namespace hetsim;

// Errors the module itself raises: a bad option value (hetsim.OptionError,
// a ValueError) and an output that cannot be written (hetsim.OutputError,
// an OSError).
class OptionError : public Error {
 public:
  using Error::Error;
};
class OutputError : public Error {
 public:
  using Error::Error;
};

// The Python exception classes, made once at import.
struct ExceptionClasses {
  py::handle error, scene_error, device_error, blow_up_error, option_error, output_error;
};
ExceptionClasses exceptions;

py::handle new_exception(py::module_& m, const char* name, std::vector<py::handle> bases, const char* doc) {
  py::tuple base_tuple(bases.size());
  for (std::size_t k = 0; k < bases.size(); ++k) base_tuple[k] = py::reinterpret_borrow<py::object>(bases[k]);
  const std::string qualified = std::string("hetsim.") + name;
  PyObject* type = PyErr_NewExceptionWithDoc(qualified.c_str(), doc, base_tuple.ptr(), nullptr);
  if (!type) throw py::error_already_set();
  m.add_object(name, py::handle(type));  // the module keeps a reference; so does `exceptions`
  return type;
}

void register_exceptions(py::module_& m) {
  exceptions.error = new_exception(m, "Error", {PyExc_Exception}, "Every error hetsim raises.");
  exceptions.scene_error = new_exception(m, "SceneError", {exceptions.error, PyExc_ValueError},
                                         "A scene that cannot be read or is not valid: the message names the file, "
                                         "the field and the value.");
  exceptions.device_error = new_exception(m, "DeviceError", {exceptions.error, PyExc_RuntimeError},
                                          "No usable OpenCL platform or device, or a kernel that does not build.");
  exceptions.blow_up_error = new_exception(m, "BlowUpError", {exceptions.error, PyExc_RuntimeError},
                                           "A step went wrong (a non-finite value, or a particle that moved farther "
                                           "than its radius); the Simulation keeps the last good state. Attributes: "
                                           "step, group ('small' or 'large'), id, non_finite.");
  exceptions.option_error = new_exception(m, "OptionError", {exceptions.error, PyExc_ValueError},
                                          "An option with a value hetsim does not take (mode, memory, sort, threads).");
  exceptions.output_error = new_exception(m, "OutputError", {exceptions.error, PyExc_OSError},
                                          "An output file that cannot be written; the target is left as it was.");
  py::register_exception_translator([](std::exception_ptr thrown) {
    try {
      std::rethrow_exception(thrown);
    } catch (const BlowUpError& e) {
      py::object error = py::reinterpret_borrow<py::object>(exceptions.blow_up_error)(e.what());
      error.attr("step") = e.step();
      error.attr("group") = group_name(e.group());
      error.attr("id") = e.id();
      error.attr("non_finite") = e.non_finite();
      PyErr_SetObject(exceptions.blow_up_error.ptr(), error.ptr());
    } catch (const SceneError& e) {
      PyErr_SetString(exceptions.scene_error.ptr(), e.what());
    } catch (const DeviceError& e) {
      PyErr_SetString(exceptions.device_error.ptr(), e.what());
    } catch (const OptionError& e) {
      PyErr_SetString(exceptions.option_error.ptr(), e.what());
    } catch (const OutputError& e) {
      PyErr_SetString(exceptions.output_error.ptr(), e.what());
    } catch (const Error& e) {
      PyErr_SetString(exceptions.error.ptr(), e.what());
    }
  });
}

// A parse or check of an option's value: its Error becomes an OptionError.
template <class Parse>
auto option(Parse&& parse) {
  try {
    return parse();
  } catch (const SceneError&) {
    throw;
  } catch (const DeviceError&) {
    throw;
  } catch (const Error& e) {
    throw OptionError(e.what());
  }
}

// What the scene argument names: a path (str or os.PathLike) or a mapping,
// read as JSON through json.dumps. The name messages and the report give a
// scene from a mapping.
constexpr const char* kMappingSceneName = "<dict>";
struct SceneSource {
  std::string path;  // empty for a mapping
  std::string json;  // a mapping's text
};

SceneSource scene_source(const py::object& scene) {
  const py::module_ os = py::module_::import("os");
  if (py::isinstance<py::str>(scene) || py::isinstance(scene, os.attr("PathLike")))
    return {os.attr("fsdecode")(scene).cast<std::string>(), ""};
  if (py::isinstance(scene, py::module_::import("collections.abc").attr("Mapping")))
    return {"", py::module_::import("json").attr("dumps")(scene).cast<std::string>()};
  throw py::type_error("scene must be a path (str or os.PathLike) or a dict, not " +
                       py::str(py::type::of(scene).attr("__name__")).cast<std::string>());
}

// A Simulation and the bookkeeping of its run that the report needs, as the
// CLI's run loop keeps it.
class PySimulation {
 public:
  PySimulation(Scene scene, const SimulationOptions& options, std::string scene_name)
      : sim_(std::move(scene), options) {
    summary_.scene_path = std::move(scene_name);
    sim_.particles();  // the snapshot the arrays view exists from the start
  }

  // n steps with the GIL released; Ctrl-C (any pending signal) stops after
  // the current step, every ~100 ms checked. A blow-up keeps the last good
  // state and is recorded for the report, as in the CLI.
  void step(long long n) {
    if (n < 0) throw OptionError("step: n must be >= 0, got " + std::to_string(n));
    const Busy busy(*this);
    {
      py::gil_scoped_release released;
      auto last_check = std::chrono::steady_clock::now();
      for (long long s = 0; s < n; ++s) {
        const auto start = std::chrono::steady_clock::now();
        try {
          sim_.step();
        } catch (const BlowUpError& e) {
          summary_.status = "blow_up";
          summary_.error = e.what();
          throw;
        }
        const auto end = std::chrono::steady_clock::now();
        summary_.record_step(std::chrono::duration<double, std::milli>(end - start).count(), sim_);
        if (end - last_check > std::chrono::milliseconds(100) && s + 1 < n) {
          last_check = end;
          py::gil_scoped_acquire acquired;
          if (PyErr_CheckSignals() != 0) {
            sim_.particles();
            throw py::error_already_set();
          }
        }
      }
    }
    // With the GIL held, so that no Python thread reads the arrays while
    // they change.
    sim_.particles();
  }

  Simulation& sim() {
    check_idle();
    return sim_;
  }
  const RunSummary& summary() const { return summary_; }

  // A read-only view of one field of every particle record, the Simulation
  // (owner) as its base. columns 2: an (n, 2) array of the field and the
  // one after it.
  template <class T>
  py::array field(py::handle owner, std::size_t offset, int columns) {
    const std::vector<ParticleRecord>& records = sim().particles();
    const auto* base = reinterpret_cast<const char*>(records.data()) + offset;
    std::vector<py::ssize_t> shape{py::ssize_t(records.size())}, strides{py::ssize_t(sizeof(ParticleRecord))};
    if (columns == 2) {
      shape.push_back(2);
      strides.push_back(py::ssize_t(sizeof(T)));
    }
    py::array view(py::dtype::of<T>(), shape, strides, base, owner);
    view.attr("flags").attr("writeable") = false;
    return view;
  }

 private:
  // step() runs without the GIL: another Python thread must not use the
  // Simulation meanwhile. The flag changes with the GIL held only.
  void check_idle() const {
    if (stepping_) throw Error("this Simulation is stepping in another thread");
  }
  class Busy {
   public:
    explicit Busy(PySimulation& owner) : owner_(owner) {
      owner_.check_idle();
      owner_.stepping_ = true;
    }
    ~Busy() { owner_.stepping_ = false; }
    Busy(const Busy&) = delete;
    Busy& operator=(const Busy&) = delete;

   private:
    PySimulation& owner_;
  };

  Simulation sim_;
  RunSummary summary_;
  bool stepping_ = false;
};

// The arrays view ParticleRecord's fields in place.
static_assert(std::is_standard_layout_v<ParticleRecord>);
static_assert(std::is_same_v<std::underlying_type_t<Group>, int>);
static_assert(offsetof(ParticleRecord, y) == offsetof(ParticleRecord, x) + sizeof(float));
static_assert(offsetof(ParticleRecord, vy) == offsetof(ParticleRecord, vx) + sizeof(float));

std::unique_ptr<PySimulation> make_simulation(const py::object& scene, const std::string& mode,
                                              const std::string& memory, const std::string& device, int threads,
                                              const std::string& sort) {
  SimulationOptions options;
  option([&] {
    options.mode = parse_enum<Mode>(mode);
    options.shared_memory = parse_enum<MemoryMode>(memory) == MemoryMode::shared;
    options.sort = parse_enum<SortMode>(sort);
    return 0;
  });
  options.device = device;
  options.threads = threads;
  const SceneSource source = scene_source(scene);
  // Loading a big scene and building the kernels take a while: without the GIL.
  py::gil_scoped_release released;
  Scene loaded = source.path.empty() ? parse_scene(source.json, kMappingSceneName) : load_scene(source.path);
  return option([&] {
    return std::make_unique<PySimulation>(std::move(loaded), options,
                                          source.path.empty() ? kMappingSceneName : source.path);
  });
}

// An output written whole or not at all (apps/output_file.h); an error
// names the file as the CLI's does, without its --flag.
template <class Write>
void write_output(const std::filesystem::path& path, Write&& write) {
  std::optional<OutputFile> out;
  try {
    out.emplace(path.string());
  } catch (const Error& e) {
    throw OutputError(e.what());
  }
  write(*out);
  try {
    out->commit();
  } catch (const Error& e) {
    throw OutputError(e.what());
  }
}

py::dict body_dict(const BodyRecord& b) {
  py::dict d;
  d["shape"] = body_shape_name(b.shape);
  d["outline"] = b.outline;
  d["position"] = b.position;
  d["angle"] = b.angle;
  d["radius"] = b.radius;
  d["centre"] = b.centre;
  d["velocity"] = b.velocity;
  d["angular_velocity"] = b.angular_velocity;
  d["mass"] = b.mass;
  d["inertia"] = b.inertia;
  return d;
}

py::dict device_dict(const DeviceInfo& d) {
  py::dict out;
  out["index"] = d.index;
  out["name"] = d.name;
  out["platform"] = d.platform;
  out["type"] = d.type;
  out["compute_units"] = d.compute_units;
  out["opencl_c_version"] = d.opencl_c_version;
  out["unified_memory"] = d.unified_memory;
  out["svm"] = d.svm;
  out["global_memory"] = d.global_memory;
  out["max_allocation"] = d.max_allocation;
  out["correctly_rounded_sqrt"] = d.correctly_rounded_sqrt;
  return out;
}

// A vector handed to NumPy without a copy: the array owns it.
template <class T>
py::array_t<T> owned_array(std::vector<T> values) {
  auto* owned = new std::vector<T>(std::move(values));
  py::capsule free_when_done(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(py::ssize_t(owned->size()), owned->data(), free_when_done);
}

// The outputs. Each is one function of a path (the VTK time series and the
// checkpoint add theirs beside these).
void bind_outputs(py::class_<PySimulation>& simulation) {
  simulation.def(
      "write_csv",
      [](PySimulation& self, const std::filesystem::path& path) {
        write_output(path, [&](OutputFile& out) { write_particles_csv(out, self.sim()); });
      },
      py::arg("path"), "Writes the particles as `hetsim run --out` does: group,id,x,y,vx,vy,radius,angle,angular_velocity.");
  simulation.def(
      "write_report",
      [](PySimulation& self, const std::filesystem::path& path) {
        write_output(path, [&](OutputFile& out) { write_report_json(out, self.sim(), self.summary()); });
      },
      py::arg("path"),
      "Writes the JSON report of the steps taken so far, as `hetsim run --report` does (status "
      "'blow_up' after a BlowUpError).");
  simulation.def(
      "write_checkpoint",
      [](PySimulation& self, const std::filesystem::path& path) {
        try {
          write_checkpoint_file(path.string(), self.sim());
        } catch (const SceneError&) {
          throw;
        } catch (const Error& e) {
          throw OutputError(e.what());
        }
      },
      py::arg("path"),
      "Writes the whole state atomically, as `hetsim run --checkpoint` does (docs/checkpoint.md).");
  simulation.def(
      "resume",
      [](PySimulation& self, const std::filesystem::path& path) {
        resume_from_checkpoint(self.sim(), path.string());
        self.sim().particles();  // the arrays' snapshot, of the resumed state
      },
      py::arg("path"),
      "Continues from a checkpoint of this scene (any mode, sort or threads): the state becomes the "
      "checkpoint's, bit for bit, as `hetsim run --resume`. A checkpoint of another scene, version, a "
      "truncated or a corrupted one raises hetsim.Error, naming the file, and changes nothing.");
}

// `hetsim run --vtk DIR`'s time series, written step by step from Python.
void bind_vtk_series(py::module_& m) {
  py::class_<VtkSeries>(m, "VtkSeries", R"(A ParaView time series in a folder (docs/outputs.md).

VtkSeries(dir) makes dir (and its missing parents) and checks that it can be
written; write(sim) adds sim's current step: the particles, bodies and walls
as .vtp files, listed with their times in particles.pvd, bodies.pvd and
walls.pvd.)")
      .def(py::init([](const std::filesystem::path& dir) {
             try {
               return std::make_unique<VtkSeries>(dir.string());
             } catch (const Error& e) {
               throw OutputError(e.what());
             }
           }),
           py::arg("dir"))
      .def(
          "write",
          [](VtkSeries& series, PySimulation& sim) {
            try {
              series.write_step(sim.sim());
            } catch (const Error& e) {
              throw OutputError(e.what());
            }
          },
          py::arg("sim"), "Writes sim's current step.")
      .def_property_readonly("steps_written", &VtkSeries::steps_written);
}

}  // namespace

PYBIND11_MODULE(hetsim, m) {
  m.doc() = "Hetsim, a heterogeneous CPU+GPU simulator of mixed-size 2D particles (README.md, \"Python\").";
  register_exceptions(m);
  m.attr("SMALL") = int(Group::small);
  m.attr("LARGE") = int(Group::large);

  m.def("devices", [] {
    py::list out;
    for (const DeviceInfo& d : list_devices()) out.append(device_dict(d));
    return out;
  }, "The OpenCL devices, as `hetsim devices` lists them: a list of dicts.");

  py::class_<PySimulation> simulation(m, "Simulation", R"(A simulation of a scene (docs/scenes.md).

scene: a path to a JSON scene, or a dict of one (messages name it "<dict>").
mode: "hetero", "gpu", "cpu" or "reference"; memory: "shared" or "copy" (the
hetero mode's buffers); device: an index, a type or part of a name
("" = $HETSIM_DEVICE, else the first GPU, else the first CPU device);
threads: oneTBB workers (0 = all cores); sort: "off", "incremental" or "full".
As `hetsim run`'s options of those names.

positions, velocities, angles, angular_velocities, ids, radii and groups are read-only NumPy views of the
simulation's particle records, small then large, each group in id order: no
copy, and they follow the state (after step() they show the new one). Copy
one (np.array(a)) to keep it.)");
  simulation.def(py::init(&make_simulation), py::arg("scene"), py::arg("mode") = "hetero",
                 py::arg("memory") = "shared", py::arg("device") = "", py::arg("threads") = 0,
                 py::arg("sort") = "off");
  simulation.def("step", &PySimulation::step, py::arg("n") = 1,
                 "Takes n steps, without the GIL. Raises BlowUpError (the last good state kept) and stops "
                 "on Ctrl-C after the current step.");
  simulation.def_property_readonly("steps", [](PySimulation& self) { return self.sim().steps_taken(); });
  simulation.def_property_readonly("time", [](PySimulation& self) { return self.sim().time(); },
                                   "Simulated seconds: steps * dt.");
  simulation.def_property_readonly("dt", [](PySimulation& self) { return self.sim().physics().dt; });
  simulation.def_property_readonly("mode", [](PySimulation& self) { return mode_name(self.sim().mode()); });
  simulation.def_property_readonly("description", [](PySimulation& self) { return self.sim().description(); },
                                   "The back end, as the report's 'backend'.");

  const auto positions = [](py::object self) {
    return self.cast<PySimulation&>().field<float>(self, offsetof(ParticleRecord, x), 2);
  };
  simulation.def_property_readonly("positions", positions, "(n, 2) float32, m.");
  const auto velocities = [](py::object self) {
    return self.cast<PySimulation&>().field<float>(self, offsetof(ParticleRecord, vx), 2);
  };
  simulation.def_property_readonly("velocities", velocities, "(n, 2) float32, m/s.");
  const auto radii = [](py::object self) {
    return self.cast<PySimulation&>().field<float>(self, offsetof(ParticleRecord, radius), 1);
  };
  simulation.def_property_readonly("radii", radii, "(n,) float32, m.");
  const auto angles = [](py::object self) {
    return self.cast<PySimulation&>().field<float>(self, offsetof(ParticleRecord, angle), 1);
  };
  simulation.def_property_readonly("angles", angles, "(n,) float32, rad, in (-pi, pi].");
  const auto angular_velocities = [](py::object self) {
    return self.cast<PySimulation&>().field<float>(self, offsetof(ParticleRecord, angular_velocity), 1);
  };
  simulation.def_property_readonly("angular_velocities", angular_velocities,
                                   "(n,) float32, rad/s, counter-clockwise.");
  const auto ids = [](py::object self) {
    return self.cast<PySimulation&>().field<std::int32_t>(self, offsetof(ParticleRecord, id), 1);
  };
  simulation.def_property_readonly("ids", ids, "(n,) int32: each particle's id within its group.");
  const auto groups = [](py::object self) {
    return self.cast<PySimulation&>().field<std::int32_t>(self, offsetof(ParticleRecord, group), 1);
  };
  simulation.def_property_readonly("groups", groups, "(n,) int32: hetsim.SMALL or hetsim.LARGE.");

  simulation.def("kinetic_energy", [](PySimulation& self) { return self.sim().kinetic_energy(); },
                 "Of the particles, translation and rotation, J (per metre of depth: the densities are areal).");
  simulation.def("rotational_energy", [](PySimulation& self) { return self.sim().rotational_energy(); },
                 "The rotation's share of kinetic_energy(), J.");
  simulation.def("momentum", [](PySimulation& self) { return self.sim().momentum(); });
  simulation.def_property_readonly(
      "neighbour_list_builds", [](PySimulation& self) { return self.sim().neighbour_list_builds(); },
      "How many times the grains' neighbour lists were built (scene small.neighbour_skin).");
  simulation.def_property_readonly(
      "large_list_builds", [](PySimulation& self) { return self.sim().large_list_builds(); },
      "How many times the oneTBB pool built the large particles' neighbour lists (cpu and hetero modes).");
  simulation.def("fluid_relative_density",
                 [](PySimulation& self) { return owned_array(self.sim().fluid_relative_density()); },
                 "A fluid scene's density relative to rest of every small particle in id order, float32 "
                 "(empty for grains); a new array.");
  simulation.def("bodies", [](PySimulation& self) {
    py::list out;
    for (const BodyRecord& b : self.sim().bodies()) out.append(body_dict(b));
    return out;
  }, "The free rigid bodies now: a list of dicts.");
  simulation.def("profile", [](PySimulation& self) {
    py::dict out;
    const StepProfile& profile = self.sim().last_profile();
    for (const auto& [phase, name] : EnumNames<Phase>::table) out[name] = profile[phase];
    return out;
  }, "The last step's wall-clock ms per phase (the report's phase_ms keys; 0 where a mode has no such work).");
  bind_outputs(simulation);
  bind_vtk_series(m);
}
