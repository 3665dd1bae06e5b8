<?xml version='1.0' encoding='UTF-8'?>
<!-- PlotJuggler layout for a trt fly bag (docs/FLIGHT_LOG.md). -->
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab containers="1" tab_name="attitude">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.3333;0.3333;0.3333">
     <DockArea name="attitude truth [rad]">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range right="1" top="1" bottom="0" left="0"/>
       <limitY/>
       <curve name="/trt/ground_truth/euler/x" color="#1f77b4"/>
       <curve name="/trt/ground_truth/euler/y" color="#ff7f0e"/>
       <curve name="/trt/ground_truth/euler/z" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="attitude estimate and setpoint [rad]">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range right="1" top="1" bottom="0" left="0"/>
       <limitY/>
       <curve name="/trt/attitude/euler/x" color="#1f77b4"/>
       <curve name="/trt/attitude/euler/y" color="#ff7f0e"/>
       <curve name="/trt/setpoint/roll" color="#2ca02c"/>
       <curve name="/trt/setpoint/pitch" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="body rates [rad/s]">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range right="1" top="1" bottom="0" left="0"/>
       <limitY/>
       <curve name="/trt/ground_truth/angular_velocity/x" color="#1f77b4"/>
       <curve name="/trt/ground_truth/angular_velocity/y" color="#ff7f0e"/>
       <curve name="/trt/ground_truth/angular_velocity/z" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab containers="1" tab_name="position">
   <Container>
    <DockSplitter orientation="-" count="2" sizes="0.5000;0.5000">
     <DockArea name="position [m]">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range right="1" top="1" bottom="0" left="0"/>
       <limitY/>
       <curve name="/trt/ground_truth/position/x" color="#1f77b4"/>
       <curve name="/trt/ground_truth/position/y" color="#ff7f0e"/>
       <curve name="/trt/ground_truth/position/z" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="velocity [m/s]">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range right="1" top="1" bottom="0" left="0"/>
       <limitY/>
       <curve name="/trt/ground_truth/velocity/x" color="#1f77b4"/>
       <curve name="/trt/ground_truth/velocity/y" color="#ff7f0e"/>
       <curve name="/trt/ground_truth/velocity/z" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab containers="1" tab_name="actuators">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.3333;0.3333;0.3333">
     <DockArea name="thrust commanded, delivered [N]">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range right="1" top="1" bottom="0" left="0"/>
       <limitY/>
       <curve name="/trt/actuator_command/thrust[0]" color="#1f77b4"/>
       <curve name="/trt/actuator_command/thrust[1]" color="#ff7f0e"/>
       <curve name="/trt/actuator_command/thrust[2]" color="#2ca02c"/>
       <curve name="/trt/ground_truth/thrust[0]" color="#d62728"/>
       <curve name="/trt/ground_truth/thrust[1]" color="#9467bd"/>
       <curve name="/trt/ground_truth/thrust[2]" color="#8c564b"/>
      </plot>
     </DockArea>
     <DockArea name="tilt commanded, delivered [rad]">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range right="1" top="1" bottom="0" left="0"/>
       <limitY/>
       <curve name="/trt/actuator_command/tilt[0]" color="#1f77b4"/>
       <curve name="/trt/actuator_command/tilt[1]" color="#ff7f0e"/>
       <curve name="/trt/actuator_command/tilt[2]" color="#2ca02c"/>
       <curve name="/trt/ground_truth/tilt[0]" color="#d62728"/>
       <curve name="/trt/ground_truth/tilt[1]" color="#9467bd"/>
       <curve name="/trt/ground_truth/tilt[2]" color="#8c564b"/>
      </plot>
     </DockArea>
     <DockArea name="controller mode">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range right="1" top="1" bottom="0" left="0"/>
       <limitY/>
       <curve name="/trt/controller_status/mode" color="#1f77b4"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab containers="1" tab_name="sensors">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.3333;0.3333;0.3333">
     <DockArea name="gyro [rad/s]">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range right="1" top="1" bottom="0" left="0"/>
       <limitY/>
       <curve name="/trt/imu/angular_velocity/x" color="#1f77b4"/>
       <curve name="/trt/imu/angular_velocity/y" color="#ff7f0e"/>
       <curve name="/trt/imu/angular_velocity/z" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="accelerometer [m/s^2]">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range right="1" top="1" bottom="0" left="0"/>
       <limitY/>
       <curve name="/trt/imu/linear_acceleration/x" color="#1f77b4"/>
       <curve name="/trt/imu/linear_acceleration/y" color="#ff7f0e"/>
       <curve name="/trt/imu/linear_acceleration/z" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="barometer [Pa]">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range right="1" top="1" bottom="0" left="0"/>
       <limitY/>
       <curve name="/trt/baro/fluid_pressure" color="#1f77b4"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins>
  <plugin ID="DataLoad ROS2 bags">
   <parameters use_header_stamp="true" discard_large_arrays="true" max_array_size="100" boolean_strings_to_number="true" remove_suffix_from_strings="true" selected_topics=""/>
  </plugin>
 </Plugins>
</root>
