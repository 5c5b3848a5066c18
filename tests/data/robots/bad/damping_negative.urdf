<?xml version="1.0"?>
<!-- negative damping (the line marked ERR is where the error must point) -->
<robot name="bad">
<link name="a"><inertial><mass value="1"/></inertial>
<buoyancy><compensation>1</compensation>
<damping xyz="1 -2 3"/> <!-- ERR -->
</buoyancy></link>
</robot>
