<?xml version="1.0"?>
<!-- Lets `package://climb/...` URIs in urdf/khr3hv.urdf resolve to this repository, for our
     loader and for ROS tools alike. -->
<package format="3">
  <name>climb</name>
  <version>0.1.0</version>
  <description>KHR-3HV climbing-robot description (URDF and meshes) of the climb workbench.</description>
  <maintainer email="climb@example.invalid">climb developers</maintainer>
  <license>MIT OR Apache-2.0</license>
</package>
