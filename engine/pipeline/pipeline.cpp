// engine/pipeline/pipeline.cpp — the Engine of engine/stacom.h: load the models once (model_loading.cpp); per
// call, run the stages of engine/pipeline/stages.h in order.
#include "engine/pipeline/pipeline.h"

#include "engine/pipeline/stages.h"
#include "engine/pipeline/windows.h"

namespace stacom {

struct Engine::Impl {
  pipeline::Models models;
};

Engine::Engine(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Engine::Engine(Engine&&) noexcept = default;
Engine& Engine::operator=(Engine&&) noexcept = default;
Engine::~Engine() = default;
const std::vector<std::string>& Engine::description() const { return impl_->models.description; }

Engine Engine::load(const EngineOptions& options) {
  return Engine(std::make_unique<Impl>(Impl{pipeline::load_models(options)}));
}

Generation Engine::generate(const ObjectInput& object, const GenerateOptions& options) const {
  const pipeline::Models& models = impl_->models;
  Generation g;
  const pipeline::ProgressFn progress = [&](const Progress& p) {
    if (options.progress) options.progress(p);
  };
  const pipeline::LogFn log = [&](const std::string& line) {
    g.log.push_back(line);
    if (options.log) options.log(line);
  };
  if (models.untrained)
    log("NOTE: random weights (seeded test weights), not a trained model: the motion is not a trained model's");

  const pipeline::Request request =
      pipeline::resolve_request(object, options, *models.velocity, models.body_disc || models.interaction_disc);
  if (object.poses.dim(0) > features::kWindowFrames && !options.first_window_only) {
    if (!options.inject.empty() || !options.dump.empty())
      throw InputError(std::string(options.inject.empty() ? "--dump" : "--inject") +
                       ": works on one 128-frame window; the trajectory has " + std::to_string(object.poses.dim(0)) +
                       " frames (add --first-window, or give at most 128 frames)");
    pipeline::generate_windows(models, object, options, request, progress, log, g);
    return g;
  }
  pipeline::Overrides overrides;
  if (!options.inject.empty()) {
    overrides = pipeline::overrides_from_injection(pipeline::read_injection(options.inject), options.inject, models,
                                                   object, request);
    log("inject: " + options.inject);
  }

  progress({"geometry", 0, 0, {}});
  const pipeline::ObjectFeatures features =
      pipeline::object_features(models, object, overrides, options.mask_padded_frames, log);
  progress({"contacts", 0, 0, {}});
  const pipeline::Contacts contacts =
      pipeline::hand_contacts(models, object, features, overrides, options.mask_padded_frames, log);
  const pipeline::SamplingSetup setup =
      pipeline::setup_sampling(models, features, contacts, overrides, request, options);
  sampling::SampleResult result =
      pipeline::run_sampler(models, object.mesh, features, contacts, setup, options, progress, log);

  progress({"decoding", 0, 0, {}});
  pipeline::decode_generation(models, features, contacts, result, g);
  g.meta = pipeline::generation_record(models, request, setup, features, options, result);
  g.motion.meta_json = output::make_motion_meta(g.meta);

  if (!options.dump.empty()) {
    pipeline::write_intermediates(options.dump, models, contacts, setup, result, overrides);
    log("dump: " + options.dump);
  }
  return g;
}

void Engine::write_outputs(const Generation& generation, const ObjectInput& object, const std::string& folder) const {
  pipeline::write_generation_outputs(*impl_->models.body, generation, object, folder);
}

}  // namespace stacom
