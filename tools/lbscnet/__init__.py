"""Pure-PyTorch reference of LBSCNet (HE-Nav's perception network) for henav.

Written from /work/shared/reference/lbscnet-spec.md; no code is taken from the original repos.
Modules: configs (the two configurations), sparse (spconv / voxelisation emulation), model (the
network, original state_dict names), export (-> .hnw), convert_checkpoint (official .pth -> .hnw),
make_fixture (C++ parity fixtures). See docs/lbscnet-reference.md.
"""

__version__ = "1.0"
