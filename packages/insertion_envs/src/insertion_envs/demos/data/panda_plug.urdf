<?xml version="1.0"?>
<robot name="panda_plug">
  <!-- Generated from the MuJoCo model by insertion_envs.demos.urdf_export; do not edit. -->
  <link name="world" />
  <link name="panda_link0">
    <inertial>
      <origin xyz="-0.029189764948128253 -0.0008794657433381035 0.056603190871099385" rpy="0.07341046741656757 -1.1999954249550875 3.0813768764926777" />
      <mass value="2.91242" />
      <inertia ixx="0.012252747696960707" iyy="0.011363973692460153" izz="0.008277853961342332" ixy="0" ixz="0" iyz="0" />
    </inertial>
  </link>
  <joint name="panda_link0_fixed" type="fixed">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
    <parent link="world" />
    <child link="panda_link0" />
  </joint>
  <link name="panda_link1">
    <inertial>
      <origin xyz="1.1398820915856278e-05 -0.03126552790474081 -0.06937330600306169" rpy="0.35075755138070547 -0.0003218244096622555 0.000649127622392978" />
      <mass value="2.7063" />
      <inertia ixx="0.0160285322176929" iyy="0.0150275672674529" izz="0.0053318323877292705" ixy="0" ixz="0" iyz="0" />
    </inertial>
  </link>
  <joint name="panda_joint1" type="revolute">
    <origin xyz="0.0 0.0 0.333" rpy="0.0 -0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit lower="-2.8973" upper="2.8973" effort="87.0" velocity="0.1" />
    <parent link="panda_link0" />
    <child link="panda_link1" />
  </joint>
  <link name="panda_link2">
    <inertial>
      <origin xyz="-1.3176598960949857e-05 -0.07032155242600997 0.03117823896271728" rpy="1.9167766229882113 3.859461357267617e-05 -0.00017521667078828634" />
      <mass value="2.73046" />
      <inertia ixx="0.01637244334915408" iyy="0.01535278981143229" izz="0.005393700873410551" ixy="0" ixz="0" iyz="0" />
    </inertial>
  </link>
  <joint name="panda_joint2" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="-1.5707963267948966 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit lower="-1.7628" upper="1.7628" effort="87.0" velocity="0.1" />
    <parent link="panda_link1" />
    <child link="panda_link2" />
  </joint>
  <link name="panda_link3">
    <inertial>
      <origin xyz="0.04434830651028119 0.02492832604378841 -0.03812998477430685" rpy="0.6264282591732089 -0.6489122958975985 2.7888148684062672" />
      <mass value="2.04104" />
      <inertia ixx="0.008704799870143753" iyy="0.008526190172930978" izz="0.003659193026423079" ixy="0" ixz="0" iyz="0" />
    </inertial>
  </link>
  <joint name="panda_joint3" type="revolute">
    <origin xyz="0.0 -0.316 0.0" rpy="1.5707963267948966 -0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit lower="-2.8973" upper="2.8973" effort="87.0" velocity="0.1" />
    <parent link="panda_link2" />
    <child link="panda_link3" />
  </joint>
  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.038550293782221 0.03952560974040319 0.0247162412946246" rpy="1.1575252314938982 0.36233739516789687 0.6286468849091735" />
      <mass value="2.08129" />
      <inertia ixx="0.009006880965591569" iyy="0.008831790940714132" izz="0.003773347682245388" ixy="0" ixz="0" iyz="0" />
    </inertial>
  </link>
  <joint name="panda_joint4" type="revolute">
    <origin xyz="0.0825 0.0 0.0" rpy="1.5707963267948966 -0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit lower="-3.0718" upper="-0.4" effort="87.0" velocity="0.1" />
    <parent link="panda_link3" />
    <child link="panda_link4" />
  </joint>
  <link name="panda_link5">
    <inertial>
      <origin xyz="-6.367782928270019e-05 0.03841237238901032 -0.10997017276152862" rpy="-0.27197762684975124 0.0020967087844359425 0.0011148451336559658" />
      <mass value="3.00049" />
      <inertia ixx="0.026185811344562358" iyy="0.025242173913249646" izz="0.00534818077156696" ixy="0" ixz="0" iyz="0" />
    </inertial>
  </link>
  <joint name="panda_joint5" type="revolute">
    <origin xyz="-0.0825 0.384 0.0" rpy="-1.5707963267948966 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit lower="-2.8973" upper="2.8973" effort="12.0" velocity="0.1" />
    <parent link="panda_link4" />
    <child link="panda_link5" />
  </joint>
  <link name="panda_link6">
    <inertial>
      <origin xyz="0.05100229468882069 0.0069326729255510585 0.006168992845328932" rpy="-3.0615999655990507 -1.427768965655449 0.04852083314401893" />
      <mass value="1.3235" />
      <inertia ixx="0.004018128746503649" iyy="0.0032851445783571736" izz="0.0020794508737079693" ixy="0" ixz="0" iyz="0" />
    </inertial>
  </link>
  <joint name="panda_joint6" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="0.7853980048633671 -1.5696701507009851 0.7853980048633671" />
    <axis xyz="0.0 0.0 1.0" />
    <limit lower="-1.6573" upper="2.1127" effort="12.0" velocity="0.1" />
    <parent link="panda_link5" />
    <child link="panda_link6" />
  </joint>
  <link name="panda_link7">
    <inertial>
      <origin xyz="0.0016820910998947996 0.0016848879969427433 0.1207593210425097" rpy="1.609713104792486 0.0002288855633703483 2.356022949368464" />
      <mass value="1.01909" />
      <inertia ixx="0.0035018200169522054" iyy="0.0028604150909869496" izz="0.0011223134298179497" ixy="0" ixz="0" iyz="0" />
    </inertial>
  </link>
  <joint name="panda_joint7" type="revolute">
    <origin xyz="0.088 0.0 0.0" rpy="1.5696701488111808 -0.7853996829307202 0.0007963294674816693" />
    <axis xyz="0.0 0.0 1.0" />
    <limit lower="-2.8973" upper="2.8973" effort="12.0" velocity="0.1" />
    <parent link="panda_link6" />
    <child link="panda_link7" />
  </joint>
  <link name="plug">
    <inertial>
      <origin xyz="6.897263589762382e-22 1.4735063123583272e-21 0.055577708132879884" rpy="0.0 -0.0 0.0" />
      <mass value="0.051000000000000004" />
      <inertia ixx="5.278356641620645e-05" iyy="5.278356641620645e-05" izz="6.352154266476878e-07" ixy="0" ixz="0" iyz="0" />
    </inertial>
  </link>
  <joint name="plug_fixed" type="fixed">
    <origin xyz="0.0 0.0 0.2" rpy="0.0 -0.0 0.0" />
    <parent link="panda_link7" />
    <child link="plug" />
  </joint>
  <link name="plug_tip" />
  <joint name="plug_tip_fixed" type="fixed">
    <origin xyz="0.0 0.0 0.11" rpy="0.0 -0.0 0.0" />
    <parent link="plug" />
    <child link="plug_tip" />
  </joint>
  <link name="panda_end_effector" />
  <joint name="panda_end_effector_fixed" type="fixed">
    <origin xyz="0.0 0.0 0.21" rpy="0.0 0.0 -0.7853979999999999" />
    <parent link="panda_link7" />
    <child link="panda_end_effector" />
  </joint>
</robot>
