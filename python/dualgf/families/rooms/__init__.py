"""Room Rearrangement (App. A.3): a bedroom's furniture moved as boxes that translate and
rotate, towards the layouts of real bedrooms.

The paper's rooms are 3D-FRONT's, which may not be redistributed; the core generates a fixed,
seeded set of bedrooms instead (:mod:`dualgf.families.rooms.dataset`). Numbers on this set are
not comparable with the paper's. The family's world, fields and planners are being built
(issue 29); this package holds what exists: the room set and its pictures.
"""
