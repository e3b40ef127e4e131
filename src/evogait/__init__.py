"""evogait: evolve walking gaits for small servo humanoids (Robotis Bioloid Premium) in MuJoCo."""

__version__ = "0.1.0"
