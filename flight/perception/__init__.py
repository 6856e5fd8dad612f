"""Perception and autonomous template placement (paper, section III.B).

The chain, each piece talking only through the flight TopicBus (:mod:`flight.topics`):

    CameraFeed(robot, bus, clock)            -> camera/<name>       CameraFrame
    MarkerDetectorNode(bus, detector)        -> markers             MarkerDetections (odom)
    TransformSupervisor(bus, dictionary)     -> object_pose/<obj>   ObjectPose (filtered)
    ATSupervisor(bus, dictionary, clock)     -> scene/upsert        TemplatePlacement
                                                scene/remove        object name

:class:`flight.perception.chain.PerceptionChain` builds all four from one settings mapping;
the flight loop calls its ``poll()``.
"""
