// engine/metrics/evaluate.cpp — see evaluate.h: reading gt_contact.npz, posing the samples, and calling
// every metric whose inputs are present.
#include "engine/metrics/evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <stdexcept>

#include "engine/body/rotations.h"
#include "engine/geometry/mesh_distance.h"
#include "weights_format/npy.h"

namespace stacom::metrics {

namespace {

constexpr int64_t P = output::kMotionPersons;
constexpr int64_t H = output::kHands;

std::string format(const char* fmt, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, a, b, c, d);
  return buf;
}

// Points of one region of person p, gathered frame by frame: (T, V, 3) of all vertices → (T, n, 3).
std::vector<float> gather_region(const PosedSample& posed, int64_t person, const std::vector<int32_t>& region) {
  const int64_t T = posed.frames, V = posed.vertices_per_body, n = int64_t(region.size());
  std::vector<float> out(size_t(T * n * 3));  // (T, n, 3)
  for (int64_t t = 0; t < T; ++t) {
    const float* body = posed.vertices.data() + (t * posed.persons + person) * V * 3;
    for (int64_t i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) out[size_t((t * n + i) * 3 + k)] = body[int64_t(region[size_t(i)]) * 3 + k];
  }
  return out;
}

// The 8 upper-limb points of person p per frame: joints 16–21, then the left and the right hand centroid.
std::vector<float> upper_limb_points(const PosedSample& posed, int64_t person, const std::vector<int32_t> (&hands)[2]) {
  const int64_t T = posed.frames, J = posed.joints_per_body, V = posed.vertices_per_body;
  std::vector<float> out(size_t(T * kUpperLimbPoints * 3));  // (T, 8, 3)
  for (int64_t t = 0; t < T; ++t) {
    float* o = out.data() + t * kUpperLimbPoints * 3;
    const float* joints = posed.joints.data() + (t * posed.persons + person) * J * 3;
    for (int i = 0; i < 6; ++i)
      for (int k = 0; k < 3; ++k) o[i * 3 + k] = joints[(16 + i) * 3 + k];
    const float* body = posed.vertices.data() + (t * posed.persons + person) * V * 3;
    for (int h = 0; h < 2; ++h) {
      double c[3] = {0, 0, 0};
      for (int32_t v : hands[h])
        for (int k = 0; k < 3; ++k) c[k] += body[int64_t(v) * 3 + k];
      for (int k = 0; k < 3; ++k) o[(6 + h) * 3 + k] = float(c[k] / double(hands[h].size()));
    }
  }
  return out;
}

// Largest |joints from the file − joints from the model| over valid frames (m).
double joints_disagreement(const output::MotionFile& m, int64_t sample, const PosedSample& posed) {
  const int64_t T = m.frames, J = std::min<int64_t>(output::kMotionJoints, posed.joints_per_body);
  double worst = 0;
  for (int64_t p = 0; p < P; ++p)
    for (int64_t t = 0; t < T; ++t) {
      if (!m.valid[size_t(t)]) continue;
      const float* file = m.joints.data() + ((sample * P + p) * T + t) * output::kMotionJoints * 3;
      const float* model = posed.joints.data() + (t * P + p) * posed.joints_per_body * 3;
      for (int64_t k = 0; k < J * 3; ++k) worst = std::max(worst, double(std::fabs(file[k] - model[k])));
    }
  return worst;
}

// Ground-truth contact labels of (p, h) for the compared frames: (T,) 0/1.
std::vector<uint8_t> truth_labels(const EvalInputs& in, int64_t frames, int64_t p, int64_t h) {
  std::vector<uint8_t> out(size_t(frames), 0);
  for (int64_t t = 0; t < frames; ++t) {
    if (in.truth) {
      out[size_t(t)] = in.truth->contact_valid[size_t((t * P + p) * H + h)] >= 0.5f;  // sample 0: (T, P, 2) first
    } else {
      out[size_t(t)] = in.truth_contacts->valid[size_t((t * P + p) * H + h)];
    }
  }
  return out;
}

void add_value(EvalReport& r, const char* key, const char* label, double value, const char* unit, std::string detail) {
  r.values.push_back({key, label, value, unit, std::move(detail)});
}

}  // namespace

const MetricValue* EvalReport::find(const std::string& key) const {
  for (const MetricValue& v : values)
    if (v.key == key) return &v;
  return nullptr;
}

// ---------------------------------------------------------------------------------------------
ContactLabels read_gt_contact_npz(const std::string& path) {
  const wf::NpzReader npz(path);
  for (const char* key : {"points", "valid"})
    if (!npz.has(key))
      throw wf::FormatError(path, key, "missing (gt_contact.npz holds points (T, 2, 2, 3) and valid (T, 2, 2))");
  const wf::NpyArray points = npz.read("points"), valid = npz.read("valid");
  for (const wf::NpyArray* a : {&points, &valid})
    if (a->dtype != wf::DType::f32 && a->dtype != wf::DType::f64 && a->dtype != wf::DType::u8 &&
        a->dtype != wf::DType::b1)
      throw wf::FormatError(path, a == &points ? "points" : "valid",
                            std::string("expected float32 (or float64), got ") + wf::dtype_name(a->dtype));
  if (points.shape.size() != 4 || points.shape[0] < 1 || points.shape[1] != P || points.shape[2] != H ||
      points.shape[3] != 3)
    throw wf::FormatError(path, "points",
                          "expected (T, 2, 2, 3) [frame, person, hand, xyz], got " + points.shape_str());
  const int64_t T = points.shape[0];
  if (valid.shape != std::vector<int64_t>{T, P, H})
    throw wf::FormatError(path, "valid",
                          "expected (" + std::to_string(T) + ", 2, 2) like points, got " + valid.shape_str());
  ContactLabels c;
  c.frames = T;
  c.points = points.to_float32();
  for (size_t i = 0; i < c.points.size(); ++i)
    if (!std::isfinite(c.points[i]))
      throw wf::FormatError(path, "points", "element " + std::to_string(i) + " is NaN or infinite");
  const std::vector<float> v = valid.to_float32();
  c.valid.resize(v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    if (v[i] != 0.f && v[i] != 1.f)
      throw wf::FormatError(path, "valid",
                            "element " + std::to_string(i) + " is " + std::to_string(v[i]) + ", expected 0 or 1");
    c.valid[i] = uint8_t(v[i]);
  }
  return c;
}

bool looks_like_gt_contact_npz(const std::string& path) {
  const wf::NpzReader npz(path);
  return npz.has("points") && npz.has("valid") && !npz.has("global_orient");
}

// ---------------------------------------------------------------------------------------------
PosedSample pose_sample(const body::BodyModel& model, const output::MotionFile& m, int64_t s) {
  if (s < 0 || s >= m.samples) throw std::invalid_argument("pose_sample: sample out of range");
  const int64_t T = m.frames, N = T * P;
  const int64_t nb = std::min<int64_t>(output::kMotionBetas, model.num_betas);
  constexpr int64_t Jr = body::kSmplxBodyJoints;  // 22: root + 21 body joints
  Tensor rotations({N, Jr, 9}), betas({N, nb}), transl({N, 3});
  for (int64_t p = 0; p < P; ++p)
    for (int64_t t = 0; t < T; ++t) {
      const int64_t n = t * P + p;  // frame-major batch: a frame's persons are contiguous
      const int64_t spt = (s * P + p) * T + t;
      float* R = rotations.data() + n * Jr * 9;
      body::axis_angle_to_matrix(m.global_orient.data() + spt * 3, R);
      for (int64_t j = 0; j < output::kBodyPoseJoints; ++j)
        body::axis_angle_to_matrix(m.body_pose.data() + (spt * output::kBodyPoseJoints + j) * 3, R + (j + 1) * 9);
      for (int64_t b = 0; b < nb; ++b)
        betas.data()[n * nb + b] = m.betas[size_t((s * P + p) * output::kMotionBetas + b)];
      for (int k = 0; k < 3; ++k) transl.data()[n * 3 + k] = m.transl[size_t(spt * 3 + k)];
    }
  body::BodyRequest request;
  request.vertices = true;
  const body::BodyOutputs out = body::body_forward(model, rotations, betas, transl, request);
  PosedSample posed;
  posed.frames = T;
  posed.persons = P;
  posed.vertices_per_body = model.num_vertices;
  posed.joints_per_body = model.num_joints;
  posed.vertices.assign(out.vertices.data(), out.vertices.data() + out.vertices.numel());
  posed.joints.assign(out.joints.data(), out.joints.data() + out.joints.numel());
  return posed;
}

// ---------------------------------------------------------------------------------------------
namespace {

// FID of the generated samples (with in.fid_generated) against in.fid_reference, or a skip with the reason.
void add_fid(const EvalInputs& in, EvalReport& r) {
  if (!in.features) {
    r.skipped.push_back({"fid", "needs reference motions and a motion feature extractor (stacom eval --fid-reference)"});
    return;
  }
  if (in.fid_reference.empty()) {
    r.skipped.push_back({"fid", "needs reference motions (stacom eval --fid-reference)"});
    return;
  }
  std::vector<const output::MotionFile*> generated{in.generated};
  generated.insert(generated.end(), in.fid_generated.begin(), in.fid_generated.end());
  const auto vectors = [](const std::vector<const output::MotionFile*>& files) {
    int64_t n = 0;
    for (const output::MotionFile* f : files) n += f->samples;
    return n;
  };
  const int64_t ng = vectors(generated), nr = vectors(in.fid_reference);
  if (ng < 2 || nr < 2) {
    r.skipped.push_back({"fid", "needs at least 2 generated and 2 reference samples, got " + std::to_string(ng) +
                                    " and " + std::to_string(nr)});
    return;
  }
  const double fid = motion_fid(*in.features, generated, in.fid_reference);
  add_value(r, "fid", "FID", fid, "",
            std::to_string(ng) + " generated and " + std::to_string(nr) + " reference samples, " +
                std::to_string(in.features->feature_dim()) + "-d features of " + in.features->name());
}

}  // namespace

EvalReport evaluate(const EvalInputs& in, const EvalOptions& opt) {
  if (!in.generated) throw std::invalid_argument("evaluate: no generated motion");
  if (!in.body) throw std::invalid_argument("evaluate: no body model");
  const output::MotionFile& g = *in.generated;
  output::check_motion(g);
  if (in.body->num_joints < 22 || in.body->num_joints > output::kMotionJoints)
    throw std::invalid_argument("evaluate: the body model needs the SMPL-X joints (22 to 55), it has " +
                                std::to_string(in.body->num_joints));
  EvalReport r;
  r.samples = g.samples;
  r.frames = g.frames;
  r.valid_frames = std::count(g.valid.begin(), g.valid.end(), uint8_t(1));

  // Frames compared with the ground truth: the common prefix, valid in both.
  const bool have_truth_contacts = in.truth || in.truth_contacts;
  int64_t compared = g.frames;
  if (in.truth) {
    output::check_motion(*in.truth);
    compared = std::min(compared, in.truth->frames);
    if (in.truth->samples > 1)
      r.notes.push_back("the ground truth holds " + std::to_string(in.truth->samples) + " samples: sample 0 is used");
  } else if (in.truth_contacts) {
    compared = std::min(compared, in.truth_contacts->frames);
  }
  const int64_t truth_frames = in.truth ? in.truth->frames : in.truth_contacts ? in.truth_contacts->frames : g.frames;
  if (have_truth_contacts && truth_frames != g.frames)
    r.notes.push_back("the generated motion has " + std::to_string(g.frames) + " frames, the ground truth " +
                      std::to_string(truth_frames) + ": frames 0.." + std::to_string(compared - 1) + " are compared");
  std::vector<uint8_t> compare_mask(size_t(g.frames), 0);  // (T,) over the generated frames
  for (int64_t t = 0; t < compared; ++t)
    compare_mask[size_t(t)] = g.valid[size_t(t)] && (!in.truth || in.truth->valid[size_t(t)]);
  r.compared_frames = have_truth_contacts ? std::count(compare_mask.begin(), compare_mask.end(), uint8_t(1)) : 0;
  if (in.truth) {
    double worst = 0;
    for (int64_t t = 0; t < compared; ++t)
      if (compare_mask[size_t(t)])
        for (int k = 0; k < 16; ++k)
          worst = std::max(worst, double(std::fabs(g.object_poses[size_t(t * 16 + k)] -
                                                   in.truth->object_poses[size_t(t * 16 + k)])));
    if (worst > 1e-3)
      r.notes.push_back(format(
          "the object poses of the two files differ by up to %.3g: do they describe the same trajectory?", worst));
  }

  // Body regions of the model.
  std::vector<int32_t> hands[2], feet[2];
  for (int h = 0; h < 2; ++h) {
    hands[h] = vertices_of_joints(*in.body, hand_joints(h));
    feet[h] = vertices_of_joints(*in.body, foot_joints(h));
    if (hands[h].empty() || feet[h].empty())
      throw std::invalid_argument("evaluate: the body model has no vertices skinned mainly to a hand or a foot");
  }

  std::unique_ptr<geometry::MeshDistance> object;
  if (in.object) object = std::make_unique<geometry::MeshDistance>(*in.object);
  std::vector<geometry::Vec3> keypoints;
  if (in.object && in.truth) keypoints = object_keypoints(*in.object, opt.keypoint_seed);

  // Ground-truth fields of the IDF (sample 0 of the ground truth), over its own frames.
  std::vector<float> truth_field[2];
  if (in.object && in.truth) {
    const PosedSample truth_posed = pose_sample(*in.body, *in.truth, 0);
    for (int64_t p = 0; p < P; ++p)
      truth_field[p] =
          interaction_distance_field(upper_limb_points(truth_posed, p, hands).data(), keypoints,
                                     in.truth->object_poses.data(), in.truth->frames, in.truth->valid.data());
  }

  MeanAccumulator drift, sliding, idf;
  double worst_joints = 0;
  for (int64_t s = 0; s < g.samples; ++s) {
    const PosedSample posed = pose_sample(*in.body, g, s);
    worst_joints = std::max(worst_joints, joints_disagreement(g, s, posed));
    for (int64_t p = 0; p < P; ++p) {
      for (int h = 0; h < 2; ++h) {
        const std::vector<float> hand = gather_region(posed, p, hands[h]);  // (T, n, 3)
        const int64_t n = int64_t(hands[h].size());
        if (object && have_truth_contacts) {
          const std::vector<uint8_t> predicted = surface_contact(*object, g.object_poses.data(), hand.data(), compared,
                                                                 n, compare_mask.data(), opt.contact_distance);
          count_contacts(predicted.data(), truth_labels(in, compared, p, h).data(), compare_mask.data(), compared,
                         r.contact);
        }
        // The generated file's planned contacts for (s, p, h): points (T, 3), flags (T,).
        std::vector<float> points(size_t(g.frames * 3));
        std::vector<uint8_t> planned(size_t(g.frames));
        for (int64_t t = 0; t < g.frames; ++t) {
          const int64_t e = ((s * g.frames + t) * P + p) * H + h;
          planned[size_t(t)] = g.contact_valid[size_t(e)] >= 0.5f;
          for (int k = 0; k < 3; ++k) points[size_t(t * 3 + k)] = g.contact_points[size_t(e * 3 + k)];
        }
        add_hand_drift(hand.data(), g.frames, n, points.data(), planned.data(), g.valid.data(), drift);
        const std::vector<float> foot = gather_region(posed, p, feet[h]);
        add_foot_sliding(foot.data(), g.frames, int64_t(feet[h].size()), g.valid.data(), sliding, opt.foot);
      }
      if (object && in.truth) {
        const std::vector<float> field = interaction_distance_field(
            upper_limb_points(posed, p, hands).data(), keypoints, g.object_poses.data(), g.frames, g.valid.data());
        add_field_error(field.data(), truth_field[p].data(), compared, compare_mask.data(), idf);
      }
    }
    if (object) {
      // Both persons of a frame at once: a frame with a deep vertex counts once.
      add_penetration(*object, g.object_poses.data(), posed.vertices.data(), g.frames, P * posed.vertices_per_body,
                      g.valid.data(), r.penetration, opt.deep_penetration);
    }
  }
  if (worst_joints > opt.joints_mismatch_note)
    r.notes.push_back(
        format("the file's joints differ from the body model's by up to %.3g m: was it made with "
               "another body model (--body-model)?",
               worst_joints));

  // ---- collect
  if (!object && !have_truth_contacts)
    r.skipped.push_back({"contact", "needs the object mesh (--object) and ground-truth contacts (--ground-truth)"});
  else if (!object)
    r.skipped.push_back({"contact", "needs the object mesh (--object)"});
  else if (!have_truth_contacts)
    r.skipped.push_back({"contact", "needs ground-truth contacts (--ground-truth motion.npz or gt_contact.npz)"});
  else {
    const ContactCounts& c = r.contact;
    const std::string counts = "TP " + std::to_string(c.true_positive) + ", FP " + std::to_string(c.false_positive) +
                               ", TN " + std::to_string(c.true_negative) + ", FN " + std::to_string(c.false_negative);
    add_value(r, "contact_accuracy", "contact accuracy", c.accuracy(), "",
              std::to_string(c.total()) + " frame-hands (" + counts + ")");
    add_value(r, "contact_precision", "contact precision", c.precision(), "",
              c.true_positive + c.false_positive ? "" : "undefined: no hand in contact");
    add_value(r, "contact_recall", "contact recall", c.recall(), "",
              c.true_positive + c.false_negative ? "" : "undefined: the ground truth has no contact");
    add_value(r, "contact_f1", "contact F1", c.f1(), "", "");
  }
  if (!object) {
    r.skipped.push_back({"penetration", "needs the object mesh (--object)"});
  } else {
    const PenetrationStats& pen = r.penetration;
    add_value(r, "penetration_depth", "penetration mean depth", pen.depth.mean(), "m",
              pen.depth.count ? std::to_string(pen.depth.count) + " vertex-frames inside the object"
                              : "undefined: no vertex inside the object");
    add_value(r, "penetration_max_depth", "penetration max depth", pen.max_depth, "m", "");
    add_value(r, "penetration_deep_frames", "frames deeper than 4 cm", pen.deep_frame_share(), "share",
              std::to_string(pen.deep_frames) + " of " + std::to_string(pen.frames) + " sample-frames");
  }
  if (!object || !in.truth)
    r.skipped.push_back({"idf", std::string("needs ") + (!object ? "the object mesh (--object) and " : "") +
                                    "ground-truth bodies (a motion.npz as --ground-truth" +
                                    (in.truth_contacts ? "; gt_contact.npz holds contacts only)" : ")")});
  else
    add_value(r, "idf", "IDF", idf.mean(), "m²",
              "8 × 24 distances over " + std::to_string(r.compared_frames) + " frames");
  if (drift.count == 0)
    r.skipped.push_back(
        {"hand_drift", "the generated motion plans no contact (contact_valid is 0 on every valid frame)"});
  else
    add_value(r, "hand_drift", "hand drift", drift.mean(), "m", std::to_string(drift.count) + " planned frame-hands");
  add_value(
      r, "foot_sliding", "foot sliding", sliding.mean(), "m/s",
      sliding.count
          ? std::to_string(sliding.count) + " planted frame-feet"
          : "undefined: no foot within 2 cm of the floor (floor y = " + format("%g", opt.foot.floor_height) + ")");
  r.joins = join_ratios(g.joints.data(), g.samples, P, g.frames, output::kMotionJoints, g.valid.data(),
                        opt.diversity_joints, window_joins(g.meta_json, g.frames));
  if (!r.joins.empty()) {
    double worst_position = std::numeric_limits<double>::quiet_NaN(), worst_velocity = worst_position;
    for (const JoinMeasure& j : r.joins) {  // fmax skips NaN (a join whose frames are invalid)
      worst_position = std::fmax(worst_position, j.position_ratio);
      worst_velocity = std::fmax(worst_velocity, j.velocity_ratio);
    }
    const std::string detail = std::to_string(r.joins.size()) + " joins, the largest over them; 1 = as inside windows";
    add_value(r, "join_position_ratio", "join position ratio", worst_position, "", detail);
    add_value(r, "join_velocity_ratio", "join velocity ratio", worst_velocity, "", detail);
  }
  if (g.samples < 2)
    r.skipped.push_back({"diversity", "needs a batch of at least 2 samples (stacom generate --batch N)"});
  else
    add_value(
        r, "diversity", "diversity",
        diversity(g.joints.data(), g.samples, P, g.frames, output::kMotionJoints, g.valid.data(), opt.diversity_joints),
        "m",
        std::to_string(g.samples * (g.samples - 1) / 2) + " sample pairs, " + std::to_string(opt.diversity_joints) +
            " joints");
  add_fid(in, r);
  return r;
}

}  // namespace stacom::metrics
