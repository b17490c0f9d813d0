<?xml version="1.0"?>
<package format="2">
  <name>wbimp_models</name>
  <version>0.1.0</version>
  <description>Robot models of wbimp-drake: the paper's 3-DOF linear robot (Fig. 3) and Rollin' Justin.</description>
  <maintainer email="wbimp-drake@users.noreply.github.com">wbimp-drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
