"""The runtime: the one loop every run goes through and its safety (pacing, watchdog, stop on
every signal), the step record it emits, the sensor on real images, and the library API
(:class:`~hbvs.runtime.homing.HomingController`).
"""
