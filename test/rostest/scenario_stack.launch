<!-- The stack of every scenario check (included by the *_E?.test files): map server, the
     simulator paused between episodes, the global planner and the episode recorder. The
     .test file adds its controller and the scenario_metrics_check test. -->
<launch>
  <arg name="scenario"/>
  <arg name="map" default="foyer"/>
  <param name="/use_sim_time" value="true"/>
  <node pkg="deep_local_nav" type="map_server_node" name="map_server" args="$(find deep_local_nav)/worlds/maps/$(arg map).yaml"/>
  <node pkg="deep_local_nav" type="sim_node" name="sim" required="true">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="map_dirs" value="$(find deep_local_nav)/worlds/maps"/>
    <param name="start_paused" value="true"/>
    <param name="on_episode_end" value="pause"/>
    <!-- a loaded machine must not turn a slow answer into a missed tick (a different run) -->
    <param name="lockstep_timeout" value="10.0"/>
    <!-- do not start before the recorder is connected to scan and sim/state -->
    <param name="min_state_subscribers" value="1"/>
  </node>
  <node pkg="deep_local_nav" type="global_planner_node" name="global_planner" required="true"/>
  <!-- records every episode topic; the check asks it for each episode's bag -->
  <node pkg="deep_local_nav" type="episode_recorder_node" name="recorder" required="true"/>
</launch>
