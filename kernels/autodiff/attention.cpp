// kernels/autodiff/attention.cpp — the fused multi-head attention tape op (see attention.h).
#include "kernels/autodiff/attention.h"

namespace stacom {

Var multi_head_attention(Tape& tape, Var query, Var key, Var value, const MhaParams& p,
                         const uint8_t* key_padding_mask) {
  const char* who = "multi_head_attention";
  const Tensor qv = tape.value(query).contiguous(), kv = tape.value(key).contiguous(),
               vv = tape.value(value).contiguous();
  const MhaShape s = mha_shape_for(p, qv.shape(), kv.shape(), vv.shape(), who);
  const MhaWeights w = mha_weights_of(p, who);
  const MhaInputs inputs = query.id == key.id && key.id == value.id ? MhaInputs::SelfAttention
                           : key.id == value.id                     ? MhaInputs::SharedKeyValue
                                                                    : MhaInputs::Distinct;
  Tensor y = tape.arena().alloc(qv.shape());
  const bool keep = tape.any_needs_grad({query, key, value});
  MhaSaved saved;
  mha_forward_f32(s, w, inputs, qv.data(), kv.data(), vv.data(), key_padding_mask, y.data(), tape.arena(),
                  keep ? &saved : nullptr);
  // The closure holds p (its Tensors keep the weights alive) and the arena views in `saved`.
  return tape.record(y, {query, key, value}, [=](Tape& t, const Tensor& dy) {
    float* dq = nullptr;
    float* dk = nullptr;
    float* dv = nullptr;
    if (Tensor* g = t.grad_for(query)) dq = g->data();
    if (inputs != MhaInputs::SelfAttention)
      if (Tensor* g = t.grad_for(key)) dk = g->data();
    if (inputs == MhaInputs::Distinct)
      if (Tensor* g = t.grad_for(value)) dv = g->data();
    mha_backward_f32(s, mha_weights_of(p, "multi_head_attention backward"), inputs, saved, dy.data(), dq, dk, dv,
                     t.arena());
  });
}

}  // namespace stacom
