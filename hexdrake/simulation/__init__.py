"""The walking diagram and how it is run: the one builder (diagram), one episode (episode), tasks and their
runners in process, on a process pool or on Ray (tasks, runners, ray_runner, watchdog), an episode recorded as a
replay (replay) or driven live (live), and the physics alone replaying a walk's joint targets (physics_alone)."""
