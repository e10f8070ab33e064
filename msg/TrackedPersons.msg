# People around the robot, as a tracker (or the simulator) reports them.
Header header
TrackedPerson[] persons
