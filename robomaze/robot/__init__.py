"""The iCub's right arm: the icub-models URDF in MuJoCo (`model`), Pinocchio
kinematics (`kinematics`), iKin's DH table (`dh`), tilt control (`tilt`) and the
robot holding the maze board (`scene`). No Gymnasium in here."""

from .model import ARM_JOINTS, ARM_GAINS, HAND_FRAME, MODEL_NAME, icub_spec

__all__ = ["ARM_GAINS", "ARM_JOINTS", "HAND_FRAME", "MODEL_NAME", "icub_spec"]
