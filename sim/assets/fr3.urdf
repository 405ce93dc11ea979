<?xml version="1.0" encoding="utf-8"?>
<!--
  Franka Research 3 (FR3) arm without hand, with a flat square contact pad on the flange.
  Mesh-free: collision and visual geometry are capsules / cylinders / boxes.

  Sources (franka_description, Franka Robotics, Apache-2.0):
    * joint origins  : robots/fr3/kinematics.yaml (the FR3 values: d1 = 0.333, d3 = 0.316,
                       a4 = 0.0825, a5 = -0.0825, d5 = 0.384, a7 = 0.088, flange d = 0.107;
                       checked against the copy in Swiss-Battery-Technology-Center/franka_description)
    * joint limits   : robots/fr3/joint_limits.yaml (position, velocity, effort)
    * link inertials : robots/fr3/inertials.yaml, frankaemika/franka_description commit
                       14c5d6373404f20cd24e0f6d5f5ddd959588fe04 (mass, centre of mass, inertia about
                       the centre of mass in link axes). These are Franka's published FR3 values, not
                       the Panda identification of Gaze et al. Every tensor was checked to be positive
                       definite and to satisfy the triangle inequality.
    * collision capsules: sizes follow the self-collision capsules of robots/common/franka_arm.xacro;
                       link7's capsule is shortened so that it ends before the flange (the FR3 here
                       carries no hand, only the pad).

  Rotor (armature) inertia. A real FR3 joint also moves its motor rotor through the gear: the
  reflected inertia A = N^2 J_rotor sits on the joint-space diagonal. MuJoCo Menagerie's FR3
  (google-deepmind/mujoco_menagerie, franka_fr3/fr3.xml) uses armature A = 0.195 kg m^2 for joints
  1-4 and 0.074 kg m^2 for joints 5-7; those values are used here. Bullet has no armature, and a
  rigid body cannot carry inertia about one axis only (PyBullet zeroes tensors that break the
  triangle inequality), so each link i carries a massless rotor disc: + A_i about its joint axis
  (link z) and + A_i / 2 about link x and y, added to Franka's tensor below (Franka's numbers are
  kept in a comment at each link). Why it is needed: without it the joint-7 inertia (link7 + pad,
  about 3e-4 kg m^2) and the joint-1/joint-3 counter-rotation near q2 = 0 make the paper's damping
  (D up to 50 N m s/rad) explode at 500 Hz (largest eigenvalue of dt M^-1 D: 76 without, 0.82 with
  the discs, 0.47 with an exact diagonal armature; sampled over the joint range). Price: the disc's
  transverse part also loads the joints above it. Measured at pad poses of the transport task, the
  pad's apparent mass (J M^-1 J^T)^-1 is within -12..+18 % (translation) and about +-20 %
  (rotation) of "Franka links + exact diagonal armature"; the diagonal of M(q) itself is 1.1-2.7x
  that reference for joint 1 (largest at folded poses), 1.1-2.0x for joints 2-4, 1.7-2.0x for
  joint 5, 1.35x for joint 6 and exact for joint 7 (300 random poses).

  Joint damping and friction are zero on purpose: the torque-controlled impedance law in
  sim/robot.py must see the rigid-body dynamics only (Franka's own dynamics.yaml friction values are
  a Gazebo model; the real robot's estimator compensates friction, so it does not enter tau_ext).

  Links that are only frames (flange, pad_face) carry an explicit 1 g inertial because PyBullet
  gives a link without <inertial> a mass of 1 kg.

  Contact pad: 0.10 m x 0.10 m x 0.02 m, 0.10 kg (a light plastic plate with a foam face). Its
  face normal is the flange z axis; its edges are parallel to the flange x and y axes.
  Link `pad_face` is a frame at the centre of the pad's outer face, same axes as the flange.
-->
<robot name="fr3">
  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="pad_blue"><color rgba="0.20 0.40 0.85 1"/></material>

  <link name="fr3_link0">
    <inertial>
      <origin xyz="-0.0172 0.0004 0.0745" rpy="0 0 0"/>
      <mass value="2.3966"/>
      <inertia ixx="0.0090" ixy="0.0" ixz="0.0020" iyy="0.0115" iyz="0.0" izz="0.0085"/>
    </inertial>
    <visual>
      <origin xyz="-0.04 0 0.06" rpy="0 0 0"/>
      <geometry><box size="0.22 0.16 0.12"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="-0.075 0 0.06" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.06" length="0.03"/></geometry>
    </collision>
  </link>

  <joint name="fr3_joint1" type="revolute">
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <parent link="fr3_link0"/>
    <child link="fr3_link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.7437" upper="2.7437" effort="87.0" velocity="2.62"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="fr3_link1">
    <inertial>
      <origin xyz="0.0000004128 -0.0181251324 -0.0386035970" rpy="0 0 0"/>
      <mass value="2.9274653454"/>
      <!-- Franka (inertials.yaml): ixx=0.023927316485107913 ixy=1.3317903455714081e-05 ixz=-0.00011404774918616684
           iyy=0.0224821613275756 iyz=-0.0019950320628240115 izz=0.006350098258530016;
           plus the rotor disc (see top): izz + 0.195, ixx + 0.0975, iyy + 0.0975 -->
      <inertia ixx="0.121427316485" ixy="1.3317903455714081e-05" ixz="-0.00011404774918616684"
               iyy="0.119982161328" iyz="-0.0019950320628240115" izz="0.201350098259"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1915" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.283"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1915" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.283"/></geometry>
    </collision>
  </link>

  <joint name="fr3_joint2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="fr3_link1"/>
    <child link="fr3_link2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7837" upper="1.7837" effort="87.0" velocity="2.62"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="fr3_link2">
    <inertial>
      <origin xyz="0.0031828864 -0.0743221644 0.0088146084" rpy="0 0 0"/>
      <mass value="2.9355370338"/>
      <!-- Franka (inertials.yaml): ixx=0.041938946257609425 ixy=0.00020257331521090626 ixz=0.004077784227179924
           iyy=0.02514514885014724 iyz=-0.0042252158006570156 izz=0.06170214472888839;
           plus the rotor disc (see top): izz + 0.195, ixx + 0.0975, iyy + 0.0975 -->
      <inertia ixx="0.139438946258" ixy="0.00020257331521090626" ixz="0.004077784227179924"
               iyy="0.12264514885" iyz="-0.0042252158006570156" izz="0.256702144729"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.12"/></geometry>
      <material name="white"/>
    </visual>
    <visual>
      <origin xyz="0 -0.158 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.2"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>

  <joint name="fr3_joint3" type="revolute">
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <parent link="fr3_link2"/>
    <child link="fr3_link3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9007" upper="2.9007" effort="87.0" velocity="2.62"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="fr3_link3">
    <inertial>
      <origin xyz="0.0407015686 -0.0048200565 -0.0289730823" rpy="0 0 0"/>
      <mass value="2.2449013699"/>
      <!-- Franka (inertials.yaml): ixx=0.02410142547240885 ixy=0.002404694559042109 ixz=-0.002856269270114313
           iyy=0.01974053266708178 iyz=-0.002104212683891874 izz=0.019044494482244823;
           plus the rotor disc (see top): izz + 0.195, ixx + 0.0975, iyy + 0.0975 -->
      <inertia ixx="0.121601425472" ixy="0.002404694559042109" ixz="-0.002856269270114313"
               iyy="0.117240532667" iyz="-0.002104212683891874" izz="0.214044494482"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.145" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.15"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.145" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.15"/></geometry>
    </collision>
  </link>

  <joint name="fr3_joint4" type="revolute">
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="fr3_link3"/>
    <child link="fr3_link4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0421" upper="-0.1518" effort="87.0" velocity="2.62"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="fr3_link4">
    <inertial>
      <origin xyz="-0.0459100965 0.0630492960 -0.0085187868" rpy="0 0 0"/>
      <mass value="2.6155955791"/>
      <!-- Franka (inertials.yaml): ixx=0.03452998321913202 ixy=0.01322552265982813 ixz=0.01015142998484113
           iyy=0.028881621933049058 iyz=-0.0009762833870704552 izz=0.04125471171146641;
           plus the rotor disc (see top): izz + 0.195, ixx + 0.0975, iyy + 0.0975 -->
      <inertia ixx="0.132029983219" ixy="0.01322552265982813" ixz="0.01015142998484113"
               iyy="0.126381621933" iyz="-0.0009762833870704552" izz="0.236254711711"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.12"/></geometry>
      <material name="white"/>
    </visual>
    <visual>
      <origin xyz="-0.0825 0.12 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.18"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>

  <joint name="fr3_joint5" type="revolute">
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="fr3_link4"/>
    <child link="fr3_link5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8065" upper="2.8065" effort="12.0" velocity="5.26"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="fr3_link5">
    <inertial>
      <origin xyz="-0.0016039605 0.0292536262 -0.0972965990" rpy="0 0 0"/>
      <mass value="2.3271207594"/>
      <!-- Franka (inertials.yaml): ixx=0.051610278463662895 ixy=-0.005715173387783472 ixz=-0.0035673167625872135
           iyy=0.04787729713371481 iyz=0.010673985108535986 izz=0.016423625579357254;
           plus the rotor disc (see top): izz + 0.074, ixx + 0.037, iyy + 0.037 -->
      <inertia ixx="0.0886102784637" ixy="-0.005715173387783472" ixz="-0.0035673167625872135"
               iyy="0.0848772971337" iyz="0.010673985108535986" izz="0.0904236255794"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.26" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.10"/></geometry>
      <material name="white"/>
    </visual>
    <visual>
      <origin xyz="0 0.08 -0.13" rpy="0 0 0"/>
      <geometry><capsule radius="0.025" length="0.14"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.26" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.10"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0.08 -0.13" rpy="0 0 0"/>
      <geometry><capsule radius="0.025" length="0.14"/></geometry>
    </collision>
  </link>

  <joint name="fr3_joint6" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="fr3_link5"/>
    <child link="fr3_link6"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.5445" upper="4.5169" effort="12.0" velocity="4.18"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="fr3_link6">
    <inertial>
      <origin xyz="0.0597131221 -0.0410294666 -0.0101692726" rpy="0 0 0"/>
      <mass value="1.8170376524"/>
      <!-- Franka (inertials.yaml): ixx=0.005412333594383447 ixy=0.006193456360285834 ixz=0.0014219289306117652
           iyy=0.014058329545509979 iyz=-0.0013140753741120031 izz=0.016080817924212554;
           plus the rotor disc (see top): izz + 0.074, ixx + 0.037, iyy + 0.037 -->
      <inertia ixx="0.0424123335944" ixy="0.006193456360285834" ixz="0.0014219289306117652"
               iyy="0.0510583295455" iyz="-0.0013140753741120031" izz="0.0900808179242"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><capsule radius="0.05" length="0.08"/></geometry>
      <material name="white"/>
    </visual>
    <visual>
      <origin xyz="0.06 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.10"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><capsule radius="0.05" length="0.08"/></geometry>
    </collision>
  </link>

  <joint name="fr3_joint7" type="revolute">
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="fr3_link6"/>
    <child link="fr3_link7"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0159" upper="3.0159" effort="12.0" velocity="5.26"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="fr3_link7">
    <inertial>
      <origin xyz="0.0045225817 0.0086261921 -0.0161633251" rpy="0 0 0"/>
      <mass value="0.6271432862"/>
      <!-- Franka (inertials.yaml): ixx=0.00021092389150104718 ixy=-2.433299114461931e-05 ixz=4.564480393778983e-05
           iyy=0.00017718568002411474 iyz=8.744070223226438e-05 izz=5.993190599659971e-05;
           plus the rotor disc (see top): izz + 0.074, ixx + 0.037, iyy + 0.037 -->
      <inertia ixx="0.0372109238915" ixy="-2.433299114461931e-05" ixz="4.564480393778983e-05"
               iyy="0.03717718568" iyz="8.744070223226438e-05" izz="0.074059931906"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.15"/></geometry>
      <material name="grey"/>
    </visual>
    <!-- shortened self-collision capsule: spans z = -0.045 .. 0.095, ends 12 mm before the flange -->
    <collision>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><capsule radius="0.04" length="0.06"/></geometry>
    </collision>
  </link>

  <!-- flange frame (franka_description's link8): a frame only -->
  <joint name="fr3_joint8" type="fixed">
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
    <parent link="fr3_link7"/>
    <child link="fr3_link8"/>
  </joint>

  <link name="fr3_link8">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/>
    </inertial>
  </link>

  <!-- contact pad: a 0.10 x 0.10 x 0.02 m plate whose back face sits on the flange -->
  <joint name="pad_joint" type="fixed">
    <origin xyz="0 0 0.01" rpy="0 0 0"/>
    <parent link="fr3_link8"/>
    <child link="pad"/>
  </joint>

  <link name="pad">
    <!-- uniform box, m = 0.10 kg: Ixx = Iyy = m (0.1^2 + 0.02^2) / 12, Izz = m (2 * 0.1^2) / 12 -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.10"/>
      <inertia ixx="8.6667e-05" ixy="0" ixz="0" iyy="8.6667e-05" iyz="0" izz="1.6667e-04"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.10 0.10 0.02"/></geometry>
      <material name="pad_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.10 0.10 0.02"/></geometry>
    </collision>
  </link>

  <!-- frame at the centre of the pad's outer face; z is the outward face normal -->
  <joint name="pad_face_joint" type="fixed">
    <origin xyz="0 0 0.01" rpy="0 0 0"/>
    <parent link="pad"/>
    <child link="pad_face"/>
  </joint>

  <link name="pad_face">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/>
    </inertial>
  </link>
</robot>
