"""Self-collision between surface voxels (thesis S3; PHYSICS.md 2.9, 4).
Placeholder: being implemented."""


class Collider:
    def __init__(self, st):
        self.st = st

    def add_forces(self, out):
        return None
