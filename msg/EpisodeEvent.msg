# Episode boundaries, published by sim_node on sim/episode (docs/architecture.md: episodes without
# restarts). STARTED comes before the episode's first tick, ENDED after its last one.
uint8 STARTED=0
uint8 ENDED=1
Header header          # stamp: ROS time of the episode's first (STARTED) or last (ENDED) tick
uint8 event
uint32 episode
string scenario
string outcome         # ENDED: "reached", "tipped", "timeout" or "aborted" (sim/end_episode; docs/metrics.md)
float64 duration       # s of simulated time in the episode
uint64 ticks
