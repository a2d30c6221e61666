"""Adaptation on the robot: among the kicks the gate validated at a speed, a robot's own
plays choose the one that kicks farthest there (Intelligent Trial and Error, Cully et
al., *Nature* 2015). Pure: numpy and the standard library, no simulator, no Zenoh, so
the lab's study, the gate and the console can all ask the same model
(docs/design.md, "Adaptation on the robot")."""
