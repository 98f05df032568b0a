#!/usr/bin/python3
"""tools/reference/release_models.py — PyTorch reference of the public StaCOM release's networks and sampler.

The modules have exactly the module tree, state_dict key names and shapes of the release
(boycehbz/StaCOM 8d00563, facts in docs/RELEASE_NETWORKS.md §1–5), so that a release
checkpoint loads 1:1 and so that the C++ engine can be compared against PyTorch's own modules
(nn.Linear, nn.LayerNorm, nn.MultiheadAttention, nn.TransformerEncoderLayer, F.gelu, autograd).
They are written from the architecture description, not copied from the release. One module a network:

  release_layers.py          the 235-d feature layout, rotation conversions, the object-pose feature
  release_velocity.py        VelocityTransformer, the flow-matching velocity network (release class
                             InterhumanFlow_BPS_DualDisc)
  release_contact.py         ContactPointGenerator, the contact-point regressor (release class contact_point_generator)
  release_discriminators.py  AMPDiscriminator (per-joint body pose), InteractionAMPDiscriminator (two persons)
  release_sampler.py         guided_sample, the release's guided Euler sampler (§1.5), with injectable x0 and a
                             pluggable body-keypoint function for the contact loss
  release_checks.py          the self-test and the comparison with the release's own classes

This module re-exports all of them (import release_models as rm; rm.VelocityTransformer, ...). Every size is
configurable (VelocityConfig, ContactConfig, ...) so that REDUCED models with the same key names exist for fast
tests; the 235-d per-person feature layout is fixed.

Self-test (checks every key and shape against the release's listing):
    /usr/bin/python3 tools/reference/release_models.py --self-test [--listing ../shared/RELEASE_STATE_DICT.txt]
Comparison with the release's own classes (a checkout of boycehbz/StaCOM, imported at run time):
    /usr/bin/python3 tools/reference/release_models.py --compare-release PATH/TO/StaCOM [--steps 30]
"""
import pathlib
import sys

if str(pathlib.Path(__file__).resolve().parent) not in sys.path:  # the modules below import each other by name
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from release_layers import *  # noqa: E402,F401,F403
from release_velocity import *  # noqa: E402,F401,F403
from release_contact import *  # noqa: E402,F401,F403
from release_discriminators import *  # noqa: E402,F401,F403
from release_sampler import *  # noqa: E402,F401,F403
from release_checks import *  # noqa: E402,F401,F403
import release_checks  # noqa: E402

if __name__ == "__main__":
    sys.exit(release_checks.main(description=__doc__.splitlines()[0]))
